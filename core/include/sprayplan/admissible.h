#pragma once
// Admissible guns (SPEC §2): a gun stands only where it physically can. Gun j with base b_j
// and direction n_j may stand at b_j + d·n_j when the segment from b_j to that point crosses no
// triangle of the workpiece and no triangle comes within the clearance c of it. Its own
// interval [lo_j, hi_j] ⊆ [d_min, d_max] holds those d; a gun whose interval is empty does
// not exist. Everything that says [d_min, d_max] elsewhere (the solver's bounds, the pair set,
// the final statistics) means the gun's own interval.
//
// The free length ℓ_j along n_j comes from one ray; the clearance along the axis from distance
// queries, marching with steps of |D − c| (D the distance to the surface, a 1-Lipschitz
// function of d, so a step of D − c inside the free region and c − D inside the blocked one
// skips nothing wider than step_min_mm). Where a wall passes close to the axis the admissible
// d fall into several runs; the longest is the gun's interval.

#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

class SurfaceQuery;
class KeepOut;

/// Per-gun distance intervals; empty vectors mean [d_min, d_max] for every gun.
struct DistanceIntervals {
  Eigen::VectorXd lo_mm, hi_mm;

  bool empty() const { return lo_mm.size() == 0; }
  Index size() const { return static_cast<Index>(lo_mm.size()); }
  /// The rows `keep` of these intervals (empty stays empty).
  DistanceIntervals select(const std::vector<Index>& keep) const;
};

struct AdmissibilityOptions {
  double distance_min_mm = 32.5;
  double distance_max_mm = 65;
  /// Free radius around the gun position: the nozzle and its housing must not touch the part
  /// (spray guns are 30–60 mm across), and a surface this close inside the cone would take
  /// (d/c)² times the density of the gun's own target.
  double clearance_mm = 15;
  /// The ray along n_j starts this far off the base point, clear of the base's own triangle
  /// (grown with the coordinates' magnitude, as Embree rounds them to float).
  double start_offset_mm = 1e-3;
  double step_min_mm = 0.05;
  /// A gun with no admissible distance along n_j is re-aimed: directions tilted from n_j by up
  /// to this angle (in rings of 15°, eight azimuths each) are tried, and the one with the
  /// longest interval wins (the least tilt on ties). 0: dropped straight away.
  double max_tilt_deg = 45;
  /// Keep-out volumes (keep_out.h), or null: the segment from b_j to the gun may not enter
  /// one, and the gun keeps the clearance from its entry, as from the workpiece's.
  const KeepOut* keep_out = nullptr;

  bool validate(std::string* error) const;
};

struct AdmissibilitySummary {
  Index guns = 0;
  Index dropped = 0;    // empty interval
  Index shortened = 0;  // a non-empty interval narrower than [d_min, d_max]
  Index reaimed = 0;    // had no interval along n_j, stand tilted instead (not in `dropped`)
  double seconds = 0;
};

/// Admissible intervals of guns with bases `base` and unit directions `direction`, against the
/// surface in `query`. A gun with an empty interval has lo_mm > hi_mm. Bases flagged in
/// `off_surface` (the virtual strip) have no triangle of their own: their ray starts at the
/// base itself, so a strip that runs into another sheet blocks its guns.
DistanceIntervals admissible_intervals(const SurfaceQuery& query, const Points& base, const Points& direction,
                                       const AdmissibilityOptions& options, AdmissibilitySummary* summary = nullptr,
                                       const std::vector<std::uint8_t>* off_surface = nullptr);

/// d with every entry clamped into its gun's interval (unchanged when `intervals` is empty).
Eigen::VectorXd clamp_to(const DistanceIntervals& intervals, Eigen::VectorXd d);

/// Re-aims the guns whose interval is empty (options.max_tilt_deg): `direction` and `intervals`
/// change in place for the guns that find a tilted direction with room; the others stay empty.
/// Returns how many were re-aimed.
Index reaim_blocked_guns(const SurfaceQuery& query, const Points& base, Points& direction, DistanceIntervals& intervals,
                         const AdmissibilityOptions& options, const std::vector<std::uint8_t>* off_surface = nullptr);

/// The indices of the guns whose interval is non-empty, ascending.
std::vector<Index> admissible_guns(const DistanceIntervals& intervals);

}  // namespace sprayplan
