#pragma once
// Visibility of samples from guns (SPEC §2, paper §4.2), sparse in the visible pairs.
//
// A pair (gun j, sample i) is kept when sample i lies in the cone of gun j placed at d_max (the
// cone from d_max contains the cones from every d ∈ [d_min, d_max], so one pair set serves a
// whole descent), faces the gun for some d in the range, and the segment from the gun's current
// position to the sample crosses no triangle of the workpiece, a hit closer than the tolerance
// to the sample not counting. The cone has no length limit. The cone and facing tests at the
// current distance happen later, inside the influence f (deposition.h).
//
// Candidates come from a cone query on a bounding-volume hierarchy over the samples (never a
// scan of all samples); occlusion is a backend: Embree ray casting on the CPU, EGL rendering
// (visibility_egl.h), or brute force (the test oracle).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "sprayplan/admissible.h"
#include "sprayplan/mesh.h"

namespace sprayplan {

/// Pairs in CSR form by gun: the samples of gun j are samples[offsets[j] .. offsets[j + 1]),
/// ascending.
struct PairSet {
  std::vector<std::int64_t> offsets{0};
  std::vector<Index> samples;

  Index num_guns() const { return static_cast<Index>(offsets.size()) - 1; }
  std::int64_t size() const { return offsets.back(); }
};

/// The same pairs by sample: for sample i, gun[offsets[i] .. offsets[i + 1]) are its guns,
/// ascending, and pair[...] (only when asked for: 8 bytes a pair) their positions in
/// PairSet::samples.
struct PairsBySample {
  std::vector<std::int64_t> offsets;
  std::vector<std::int64_t> pair;
  std::vector<Index> gun;
};
PairsBySample transpose(const PairSet& pairs, Index num_samples, bool with_positions = false);

struct VisibilityOptions {
  double distance_min_mm = 32.5;
  double distance_max_mm = 65;
  double opening_angle_deg = 18.33;
  double hit_tolerance_mm = 1e-3;  // a hit this close to the sample is the sample's own surface
  /// Candidates from each gun's cone at its current distance only, not the d_max cone: the
  /// exact pair set of SPEC §2 at these distances, for evaluating a finished cover (it then
  /// holds no pair that a moving gun could need).
  bool at_current_distance = false;

  bool validate(std::string* error) const;
};

struct VisibilitySummary {
  std::string backend;
  std::int64_t candidates = 0;  // pairs in the d_max cones that face the gun
  std::int64_t visible = 0;     // of those, unobstructed
  double candidate_seconds = 0;
  double occlusion_seconds = 0;
};

/// A bounding-volume hierarchy over sample points, answering cone queries.
class SampleIndex {
 public:
  SampleIndex(const Points& positions, const Points& normals);

  /// Appends to `out` (ascending) the samples inside the cone of half-angle γ with apex
  /// b + d_max·n and axis −n that face a gun at b + d·n for d = d_min or d = d_max.
  void cone_candidates(const Eigen::Vector3d& b, const Eigen::Vector3d& n, double d_min, double d_max, double cos_gamma,
                       std::vector<Index>& out) const;

  const Points& positions() const { return positions_; }
  const Points& normals() const { return normals_; }
  Index size() const { return static_cast<Index>(positions_.rows()); }
  /// The samples in the hierarchy's leaf order. Points renumbered in this order (a new index
  /// over them has the same leaves, each holding consecutive numbers) come out of every query
  /// already ascending: the query then skips its sort, which costs as much as the search itself
  /// when the numbers are scattered.
  const std::vector<Index>& leaf_order() const { return order_; }

 private:
  struct Node {
    Eigen::Vector3d centre;
    double radius;
    Index begin, end;  // range in order_
    Index right;       // index of the right child, -1 for a leaf (the left child follows)
  };
  Index build(Index begin, Index end);

  Points positions_, normals_;
  std::vector<Index> order_;
  // Position and normal of order_[k] at 6k .. 6k + 5: a leaf's points lie side by side, so a
  // query streams them instead of gathering rows scattered over the whole set.
  std::vector<double> leaf_points_;
  std::vector<Node> nodes_;
};

/// Decides occlusion for candidate pairs.
class OcclusionBackend {
 public:
  virtual ~OcclusionBackend() = default;
  virtual std::string name() const = 0;         // "embree", "egl", "brute-force"
  virtual std::string description() const = 0;  // library version, renderer
  /// visible[p] = 1 when the segment from gun_positions[j] to sample_positions[samples[p]] is
  /// unobstructed (for every pair p of gun j), else 0. gun_axes are the unit spray axes, for
  /// backends that render along them.
  virtual void test(const Points& gun_positions, const Points& gun_axes, const Points& sample_positions,
                    const PairSet& candidates, double hit_tolerance_mm, std::vector<std::uint8_t>& visible) = 0;
};

/// Ray casting with Embree 3 against `occluders` (the whole workpiece).
std::unique_ptr<OcclusionBackend> make_embree_backend(const Mesh& occluders);
/// "Embree 3.13.5 ray casting": the library version linked.
std::string embree_description();
/// Every segment against every triangle in double precision: the test oracle, O(pairs × faces).
std::unique_ptr<OcclusionBackend> make_brute_force_backend(const Mesh& occluders);

/// Guns: base points b_j, unit directions n_j, current distances d_j. The candidate cones span
/// each gun's own interval when `intervals` holds one per gun (SPEC §2: admissible guns), else
/// [options.distance_min_mm, options.distance_max_mm].
PairSet compute_visibility(const SampleIndex& samples, const Points& gun_base, const Points& gun_direction,
                           const Eigen::VectorXd& distance, const VisibilityOptions& options, OcclusionBackend& backend,
                           VisibilitySummary* summary = nullptr, const DistanceIntervals& intervals = {});

/// The candidates by testing every sample against every gun: the oracle for the cone query.
PairSet brute_force_candidates(const Points& sample_positions, const Points& sample_normals, const Points& gun_base,
                               const Points& gun_direction, const VisibilityOptions& options);

/// Gun positions g_j = b_j + d_j·n_j.
Points gun_positions(const Points& base, const Points& direction, const Eigen::VectorXd& distance);

}  // namespace sprayplan
