#pragma once
// The coating a gun set lays down (SPEC §2): A_i = Q · Σ_j f_ij(d_j) · t_j over the visible
// pairs only.

#include <Eigen/Core>

#include "sprayplan/admissible.h"
#include "sprayplan/deposition.h"
#include "sprayplan/mesh.h"
#include "sprayplan/visibility.h"

namespace sprayplan {

/// The guns of one set: base points, unit directions (surface -> gun), distances (mm), spray
/// times (s). Rows/entries index the guns.
struct GunState {
  Points base;
  Points direction;
  Eigen::VectorXd distance_mm;
  Eigen::VectorXd time_s;
  /// Each gun's admissible interval (SPEC §2), or empty when unknown (a gun set read from a
  /// file without the columns).
  DistanceIntervals interval = {};

  Index size() const { return static_cast<Index>(base.rows()); }
  Points positions() const { return gun_positions(base, direction, distance_mm); }
};

/// Thickness at each point (mm). `pairs` must come from compute_visibility for these guns (or
/// any superset of the pairs that the cone and facing tests would keep). Parallel over points,
/// each summing its own pairs in gun order: deterministic for any thread count.
Eigen::VectorXd simulate_thickness(const DepositionModel& model, const Points& positions, const Points& normals,
                                   const GunState& guns, const PairSet& pairs);
/// What of a coating comes from far: the pairs whose gun stands farther than `beyond_mm` from
/// the point (|s − g| at the gun's current distance), and the thickness they lay down. The cone
/// has no length limit (SPEC §2): on a large part most pairs can be grazing ones from far guns
/// that lay down next to nothing (docs/scale.md).
struct FarDeposit {
  double beyond_mm = 0;          // set by the caller
  std::int64_t pairs = 0;        // of all the pairs
  Eigen::VectorXd thickness_mm;  // per point, the far pairs' part of the thickness
};

/// The same from the pairs by sample (transpose(pairs, #points)), for a caller that evaluates
/// one pair set under many gun states: 4 bytes a pair, against an Objective's 24 to 40. With
/// `far`, also the far pairs' share, in the same pass.
Eigen::VectorXd simulate_thickness(const DepositionModel& model, const Points& positions, const Points& normals,
                                   const GunState& guns, const PairsBySample& by_sample, FarDeposit* far = nullptr);

}  // namespace sprayplan
