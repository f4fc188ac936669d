#pragma once
// What a run will need, estimated before anything big is allocated, so that options or a part
// that cannot work are refused with one line instead of a crash, an overflowing count or the
// kernel's OOM killer minutes later.
//
// The counts follow from areas and spacings: Turk places round(area / spacing²) points, so
//   samples       = A / s²                          (A: workpiece area, s: sample spacing)
//   dense samples = A / (s / dense_factor)²
//   guns, level l = (A + A_strip) / g_l²            (g_l = gun spacing · √2^(levels−1−l))
//   A_strip       ≈ boundary length · strip width   (the virtual strip of SPEC §1)
// and the visible pairs from the footprint: a point sees the guns standing within
// r = d_max · tan γ of it (the d_max cone that the solve's pair set uses), so
//   pairs of a level ≈ points · min(guns of the level, π r² / g_l²).
// That is an upper estimate on flat parts (no occlusion, every point facing) and about right
// on curved ones.
//
// Memory is the peak of the phases, not their sum: one level's Objective lives at a time, and
// the final evaluations (samples, dense set, vertices) run one after another once the solve is
// done. Bytes per item, from the data structures and then calibrated on measured peaks:
//   per pair in a solve: 72 — PairSet index (4) and its copy into the Objective (4), the
//     Objective's PairGeometry (16, objective.h), f and ∂f (8 + 8), the by-sample transpose
//     (8 + 4), and the candidates the visibility gathers first (4 + 1 flag each, about 1.5
//     candidates a pair on the B-pillar: occlusion removes the rest);
//   per pair in a final evaluation: 24 — candidate lists while they are gathered and flattened
//     (2 × 4 a candidate), the flags, the PairSet (4), the thickness sums;
//   per sample or dense point: 240 — positions, normals, barycentrics, face, target, boundary
//     distance, interior flag, errors (~110) and the cone query's copy and tree (~130);
//   per gun, over all levels (all are kept): 300 — base, direction, interval, strip flags,
//     Turk's scratch and the Objective's neighbour weights;
//   per triangle: 250 — mesh, topology, the gun surface and Embree's BVH;
//   48 MB fixed — the libraries, Embree's scene, the allocator's slack.
// Against the resident peak of `sprayplan plan` on the B-pillar (maximum RSS, /usr/bin/time):
// defaults 206 MB estimated / 181 MB measured; --sample-spacing 2.1: 619 / 594 MB; the same
// with --dense-factor 0: 433 / 405 MB; --opening-angle 30 --dense-factor 0: 337 / 350 MB.

#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

struct PlanOptions;

/// Fewer samples than this cannot make a cover worth the name (the smoothness terms alone need
/// neighbours; 20 samples are a 5 × 4 patch): a part with fewer is refused.
inline constexpr double kMinimumSamples = 20;

struct BudgetEstimate {
  double area_mm2 = 0, boundary_mm = 0, strip_area_mm2 = 0;
  double largest_extent_mm = 0;    // of the bounding box
  double footprint_radius_mm = 0;  // R (SPEC §5)
  double samples = 0, dense_samples = 0, vertices = 0, triangles = 0;
  double judge_samples = 0;                     // the weighted rounds' judge set (planner.h wls_judge_factor)
  double guns_finest = 0, guns_all_levels = 0;  // strip included
  /// Guns of the finest level within r = d_max · tan γ of a point (capped at all of them).
  double guns_per_footprint = 0;
  double pairs_solve = 0;             // the finest level's pairs: the largest solve (the judge set's included)
  double pairs_final = 0;             // the largest of the final evaluations (samples, dense set, vertices)
  double pairs_total = 0;             // over all levels and the final evaluations: the work, not the memory
  double bytes = 0;                   // the peak, see above
  std::vector<std::string> warnings;  // one line each
};

BudgetEstimate estimate_budget(const Mesh& mesh, const MeshTopology& topology, const PlanOptions& options);

/// Memory this process may still take, in bytes, and where that figure comes from: the least of
/// MemAvailable (/proc/meminfo), the cgroup's memory.max less its memory.current, and the
/// address-space limit (ulimit -v) less the address space in use. bytes < 0: unknown.
struct AvailableMemory {
  double bytes = -1;
  std::string source;
};
AvailableMemory available_memory();

/// Refuses, with one line naming the figures and the option to change, a run that cannot work:
/// Error(kInput) when the part yields fewer than kMinimumSamples samples or no gun, or when a
/// count would
/// exceed the range of Index even at the default densities (the part is absurdly large: a
/// corrupt coordinate); Error(kUsage) when the options make a count exceed that range;
/// Error(kEnvironment) when the estimated peak exceeds the available memory. Returns the
/// estimate, with a warning when the part is smaller than one footprint (2R) across.
BudgetEstimate check_budget(const Mesh& mesh, const MeshTopology& topology, const PlanOptions& options);

/// `sprayplan evaluate`: a given gun set's final evaluations, whose distances may be anything the
/// gun table allows (up to 1e5 mm). A gun at distance d covers a disc of radius d · tan γ, so it
/// sees a share min(1, π (d tan γ)² / A) of each point set; a table of far guns sees everything
/// with every gun. Error(kEnvironment) when that would not fit, as check_budget.
void check_gun_budget(const Mesh& mesh, const MeshTopology& topology, const Eigen::VectorXd& distance_mm,
                      const PlanOptions& options);

}  // namespace sprayplan
