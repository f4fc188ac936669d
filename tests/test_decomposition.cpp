// The maths of a distributed job without a transport (coordinator/include/sprayplan/dist/
// decomposition.h): overlap hops, the tasks of a real cut, stitching, a job's content identity.
#include <gtest/gtest.h>

#include <cmath>

#include "sprayplan/dist/decomposition.h"
#include "sprayplan/options_json.h"
#include "sprayplan/shapes.h"

namespace sprayplan::dist {
namespace {

/// Samples 0..n-1 on a line; gun j sees samples j-1, j, j+1.
PairSet chain(int n) {
  PairSet p;
  p.offsets = {0};
  for (int j = 0; j < n; ++j) {
    for (int i = j - 1; i <= j + 1; ++i)
      if (i >= 0 && i < n) p.samples.push_back(i);
    p.offsets.push_back(static_cast<std::int64_t>(p.samples.size()));
  }
  return p;
}

std::vector<int> ones(const std::vector<std::uint8_t>& mask) {
  std::vector<int> out;
  for (size_t i = 0; i < mask.size(); ++i)
    if (mask[i]) out.push_back(static_cast<int>(i));
  return out;
}

TEST(Decomposition, OverlapGrowsOneVisibilityRingPerHop) {
  const int n = 12;
  const PairSet pairs = chain(n);
  const PairsBySample seen_by = transpose(pairs, n);
  std::vector<std::uint8_t> s0(n, 0), g0(n, 0);
  s0[5] = s0[6] = 1;  // the patch owns samples and guns 5 and 6
  g0[5] = g0[6] = 1;
  const Overlap one = grow_overlap(pairs, seen_by, s0, g0, 1);
  // G1 = G0 + guns seeing S0 = {4..7}; S1 = S0 + samples G0 sees = {4..7}.
  EXPECT_EQ(ones(one.guns), (std::vector<int>{4, 5, 6, 7}));
  EXPECT_EQ(ones(one.samples), (std::vector<int>{4, 5, 6, 7}));
  EXPECT_EQ(ones(one.core_samples), (std::vector<int>{5, 6}));
  const Overlap three = grow_overlap(pairs, seen_by, s0, g0, 3);
  EXPECT_EQ(ones(three.guns), (std::vector<int>{2, 3, 4, 5, 6, 7, 8, 9}));
  EXPECT_EQ(ones(three.samples), (std::vector<int>{2, 3, 4, 5, 6, 7, 8, 9}));
  EXPECT_EQ(ones(three.core_samples), (std::vector<int>{3, 4, 5, 6, 7, 8}));
  // The ends of the line clip the rings.
  std::vector<std::uint8_t> e0(n, 0), h0(n, 0);
  e0[0] = h0[0] = 1;
  EXPECT_EQ(ones(grow_overlap(pairs, seen_by, e0, h0, 2).guns), (std::vector<int>{0, 1, 2}));
}

TEST(Decomposition, StitchTakesEachOwnersValuesAndSaysWhatIsMissing) {
  PatchResult a, b;
  a.gun_ids = {0, 2};
  a.distance_mm = Eigen::Vector2d(40, 42);
  a.time_s = Eigen::Vector2d(1, 3);
  a.sample_ids = {1};
  a.weight = Eigen::VectorXd::Constant(1, 2.0);
  b.gun_ids = {1};
  b.distance_mm = Eigen::VectorXd::Constant(1, 41);
  b.time_s = Eigen::VectorXd::Constant(1, 2);
  b.sample_ids = {0, 2};
  b.weight = Eigen::Vector2d(0.5, 4);
  const Stitched s = stitch({a, b}, 4, 3);
  EXPECT_EQ(s.distance_mm.head(3), Eigen::Vector3d(40, 41, 42));
  EXPECT_EQ(s.time_s.head(3), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.weight, Eigen::Vector3d(0.5, 2, 4));
  EXPECT_EQ(s.guns_missing, 1);  // gun 3 is nobody's
  EXPECT_TRUE(std::isnan(s.time_s[3]));
  EXPECT_EQ(s.samples_missing, 0);
}

PlanOptions small_options() {
  PlanOptions o;
  o.sample_spacing_mm = 6;
  o.gun_spacing_mm = 6;
  o.levels = 2;
  o.max_iterations = 40;
  o.wls_rounds = 0;
  o.dense_factor = 0;
  o.turk_iterations = 10;
  return o;
}

Mesh small_plane() {
  ShapeOptions so;
  so.edge_length_mm = 5;
  Mesh m = generate_shape(Shape::kPlane, so);
  m.vertices.leftCols(2) *= 0.5;  // 100 × 100 mm
  return m;
}

TEST(Decomposition, TasksOwnEverySampleAndGunOnceAndTheirHalosSeeThem) {
  const PlanOptions o = small_options();
  PlanSetup setup = prepare_plan(small_plane(), o);
  const SampleIndex index(setup.result.samples.points.position, setup.result.samples.points.normal);
  const Decomposition dec = decompose(setup, index, o, 3, 2);
  const Index m = setup.result.samples.points.size(), n = setup.levels.back().size();
  ASSERT_EQ(dec.tasks.size(), 3u);
  EXPECT_TRUE(dec.coarse_solved);
  std::vector<int> sample_owners(static_cast<size_t>(m), 0), gun_owners(static_cast<size_t>(n), 0);
  for (const PatchTask& t : dec.tasks) {
    ASSERT_EQ(t.levels.size(), 1u);  // two levels: the coarse one was solved globally
    const PatchTask::Level& l = t.levels.back();
    for (Index q = 0; q < t.owned_samples; ++q) ++sample_owners[t.sample_ids[q]];
    for (Index q = 0; q < l.owned_guns; ++q) ++gun_owners[l.gun_ids[q]];
    EXPECT_GT(static_cast<Index>(t.sample_ids.size()), t.owned_samples);  // a halo
    EXPECT_GT(static_cast<Index>(l.gun_ids.size()), l.owned_guns);
    EXPECT_EQ(t.start_distance_mm.size(), static_cast<Index>(l.gun_ids.size()));
    // Halo samples get the background deposit of the guns outside the patch; owned ones far
    // from the border get none of it, so the background is not the same everywhere.
    EXPECT_GT(t.background_mm.maxCoeff(), 0);
    for (Index q = 0; q < static_cast<Index>(t.sample_ids.size()); ++q)
      EXPECT_EQ(dec.sample_owner[t.sample_ids[q]] == t.patch_id, q < t.owned_samples);
  }
  for (Index i = 0; i < m; ++i) EXPECT_EQ(sample_owners[i], 1) << "sample " << i;
  for (Index j = 0; j < n; ++j) EXPECT_EQ(gun_owners[j], 1) << "gun " << j;
  EXPECT_LT(dec.partition.imbalance, 1.2);
  // More hops, bigger halos.
  const Decomposition wider = decompose(setup, index, o, 3, 3);
  for (int p = 0; p < 3; ++p) EXPECT_GT(wider.tasks[p].sample_ids.size(), dec.tasks[p].sample_ids.size());
}

TEST(Decomposition, TheSeamBandFreesTheGunsAroundSamplesOfTwoPatches) {
  // Guns 0, 1 of patch 0 and 2, 3 of patch 1 along a strip of samples 0..4; only sample 2 is
  // coated by both patches.
  PairSet p;
  p.offsets = {0, 2, 4, 6, 8};
  p.samples = {0, 1, 1, 2, 2, 3, 3, 4};
  const PairsBySample by = transpose(p, 5);
  const std::vector<Index> owner{0, 0, 1, 1};
  const SeamBand one = seam_band(p, by, owner, 1);
  EXPECT_EQ(one.guns, (std::vector<Index>{1, 2}));
  EXPECT_EQ(one.samples, (std::vector<Index>{1, 2, 3}));
  EXPECT_EQ(one.pairs.offsets, (std::vector<std::int64_t>{0, 2, 4}));
  EXPECT_EQ(one.pairs.samples, (std::vector<Index>{0, 1, 1, 2}));  // renumbered into the band
  const SeamBand two = seam_band(p, by, owner, 2);
  EXPECT_EQ(two.guns, (std::vector<Index>{0, 1, 2, 3}));
  EXPECT_EQ(two.samples, (std::vector<Index>{0, 1, 2, 3, 4}));
  EXPECT_EQ(two.pairs.samples, p.samples);
  // One patch: no seam.
  EXPECT_TRUE(seam_band(p, by, {0, 0, 0, 0}, 2).guns.empty());
}

TEST(Decomposition, AJobsIdentityCoversItsContent) {
  JobDescription job;
  job.job_id = "j";
  job.workpiece = small_plane();
  job.patches = 2;
  PatchTask t;
  t.patch_id = 0;
  t.sample_ids = {0, 1, 2};
  t.target_mm = Eigen::Vector3d(0.02, 0.02, 0.02);
  const std::uint64_t h = content_hash(job, {t});
  EXPECT_EQ(content_hash(job, {t}), h);  // deterministic
  JobDescription angle = job;
  PlanOptions wider;
  wider.deposition.opening_angle_deg = 25;  // the red team's reused id with another opening angle
  angle.settings.options_json = options_to_json(wider).dump();
  EXPECT_NE(content_hash(angle, {t}), h);
  JobDescription moved = job;
  moved.workpiece.vertices(3, 2) += 1e-9;
  EXPECT_NE(content_hash(moved, {t}), h);
  PatchTask other = t;
  other.target_mm[1] = 0.021;
  EXPECT_NE(content_hash(job, {other}), h);
  EXPECT_NE(content_hash(job, {t, t}), h);
  JobDescription renamed = job;
  renamed.job_id = "k";  // the id itself is not content
  EXPECT_EQ(content_hash(renamed, {t}), h);
  EXPECT_EQ(wire_job_id("j", 0xabcULL), "j~0000000000000abc");
}

}  // namespace
}  // namespace sprayplan::dist
