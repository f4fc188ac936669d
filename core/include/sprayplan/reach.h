#pragma once
// Reachable surface (SPEC §2): a point is reachable when some admissible gun can coat it at a
// useful rate. A point that a gun reaches only at grazing incidence, at a few percent of the
// rate it gives the surface straight below it, can be brought to the target only by spraying
// that gun's own footprint many times over (a lip's underside 25 mm over a plate, reached only
// from beside the lip). Such a point is reported apart, not averaged in, and weighs nothing in
// the objective: chasing it over-coats everything else the gun reaches.

#include <cstdint>
#include <vector>

#include "sprayplan/deposition.h"
#include "sprayplan/mesh.h"
#include "sprayplan/visibility.h"

namespace sprayplan {

/// f (1/mm²) at the centre of the cone, head on, at `distance_mm`: what a gun gives the
/// surface straight below it.
double nominal_influence(const DepositionModel& model, double distance_mm);

/// 1 for each sample that some pair (sample, gun j) coats at f ≥ min_influence (1/mm²) at one
/// of `steps` evenly spaced distances over [lo_mm[j], hi_mm[j]] (both ends; the cone and the
/// facing at that distance, the occlusion as the pair set has it). min_influence ≤ 0: every
/// sample with a pair. lo_mm, hi_mm empty: [d_min, d_max] for every gun. distance_mm (optional):
/// the guns' current distances, tried as well.
std::vector<std::uint8_t> reachable_samples(const DepositionModel& model, const Points& sample_position,
                                            const Points& sample_normal, const Points& gun_base,
                                            const Points& gun_direction, const Eigen::VectorXd& lo_mm,
                                            const Eigen::VectorXd& hi_mm, double d_min, double d_max,
                                            const PairSet& pairs, double min_influence,
                                            const Eigen::VectorXd* distance_mm = nullptr, int steps = 5);
/// The same from the pairs by sample (transpose(pairs, #samples)), for a caller that has them.
std::vector<std::uint8_t> reachable_samples(const DepositionModel& model, const Points& sample_position,
                                            const Points& sample_normal, const Points& gun_base,
                                            const Points& gun_direction, const Eigen::VectorXd& lo_mm,
                                            const Eigen::VectorXd& hi_mm, double d_min, double d_max,
                                            const PairsBySample& by_sample, double min_influence,
                                            const Eigen::VectorXd* distance_mm = nullptr, int steps = 5);

}  // namespace sprayplan
