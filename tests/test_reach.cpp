// Reachable surface: a point counts when some gun can coat it at a useful share of the nominal
// rate somewhere in its interval, not when its cone merely grazes it.
#include <gtest/gtest.h>

#include "sprayplan/reach.h"

namespace sprayplan {
namespace {

TEST(Reach, NominalInfluenceIsTheHeadOnRateAtTheConesCentre) {
  const DepositionModel model;
  EXPECT_NEAR(nominal_influence(model, 48.75), model.profile(0) * model.efficiency(0) / (48.75 * 48.75), 1e-15);
  EXPECT_NEAR(nominal_influence(model, 32.5) / nominal_influence(model, 65), 4.0, 1e-12);
}

TEST(Reach, AGrazingPointIsReachedOnlyUnderAThresholdBelowItsRate) {
  const DepositionModel model;
  // One gun over the origin looking down; A straight below it, B on a wall 5 mm to the side,
  // seen at about 80° impact.
  Points base(1, 3), dir(1, 3), pos(2, 3), nor(2, 3);
  base << 0, 0, 0;
  dir << 0, 0, 1;
  pos << 0, 0, 0, 5, 0, 10;
  nor << 0, 0, 1, -1, 0, 0;
  PairSet pairs;
  pairs.samples = {0, 1};
  pairs.offsets = {0, 2};
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(1, 40), hi = lo;
  const double g[3] = {0, 0, 40}, a[3] = {0, 0, -1}, sb[3] = {5, 0, 10}, mb[3] = {-1, 0, 0};
  const double f_b = model.influence(sb, mb, g, a), nominal = nominal_influence(model, 48.75);
  ASSERT_GT(f_b, 0);
  EXPECT_LT(f_b, 0.1 * nominal);  // a few percent of the nominal rate: grazing
  auto reach = [&](double min) { return reachable_samples(model, pos, nor, base, dir, lo, hi, 32.5, 65, pairs, min); };
  EXPECT_EQ(reach(0), (std::vector<std::uint8_t>{1, 1}));
  EXPECT_EQ(reach(0.999 * f_b), (std::vector<std::uint8_t>{1, 1}));
  EXPECT_EQ(reach(1.001 * f_b), (std::vector<std::uint8_t>{1, 0}));
  EXPECT_EQ(reach(0.1 * nominal), (std::vector<std::uint8_t>{1, 0}));
  // A gets (48.75 / 40)² ≈ 1.49 × nominal.
  EXPECT_EQ(reach(1.45 * nominal), (std::vector<std::uint8_t>{1, 0}));
  EXPECT_EQ(reach(1.5 * nominal), (std::vector<std::uint8_t>{0, 0}));
  // The pairs by sample (what the final evaluations pass) give the same answers, also to a
  // point that has no pair at all.
  const PairsBySample by = transpose(pairs, 2);
  for (double min : {0.0, 0.999 * f_b, 1.001 * f_b, 1.5 * nominal})
    EXPECT_EQ(reachable_samples(model, pos, nor, base, dir, lo, hi, 32.5, 65, by, min), reach(min)) << min;
  PairSet only_a;
  only_a.samples = {0};
  only_a.offsets = {0, 1};
  for (double min : {0.0, 0.1 * nominal}) {
    EXPECT_EQ(reachable_samples(model, pos, nor, base, dir, lo, hi, 32.5, 65, only_a, min),
              (std::vector<std::uint8_t>{1, 0}));
    EXPECT_EQ(reachable_samples(model, pos, nor, base, dir, lo, hi, 32.5, 65, transpose(only_a, 2), min),
              (std::vector<std::uint8_t>{1, 0}));
  }
}

TEST(Reach, TheWholeIntervalCountsAndTheCurrentDistanceToo) {
  const DepositionModel model;
  Points base(1, 3), dir(1, 3), pos(1, 3), nor(1, 3);
  base << 0, 0, 0;
  dir << 0, 0, 1;
  pos << 0, 0, 0;
  nor << 0, 0, 1;
  PairSet pairs;
  pairs.samples = {0};
  pairs.offsets = {0, 1};
  const double nominal = nominal_influence(model, 48.75);
  // At 200 mm the rate is 6 % of nominal; the interval reaches down to 20 mm (6 ×).
  Eigen::VectorXd lo = Eigen::VectorXd::Constant(1, 20), hi = Eigen::VectorXd::Constant(1, 200);
  EXPECT_EQ(reachable_samples(model, pos, nor, base, dir, lo, hi, 0, 0, pairs, nominal)[0], 1);
  lo[0] = 200;
  EXPECT_EQ(reachable_samples(model, pos, nor, base, dir, lo, hi, 0, 0, pairs, nominal)[0], 0);
  const Eigen::VectorXd current = Eigen::VectorXd::Constant(1, 30);
  EXPECT_EQ(reachable_samples(model, pos, nor, base, dir, lo, hi, 0, 0, pairs, nominal, &current)[0], 1);
  // Without per-gun intervals, [d_min, d_max].
  EXPECT_EQ(reachable_samples(model, pos, nor, base, dir, {}, {}, 32.5, 65, pairs, nominal)[0], 1);
  EXPECT_EQ(reachable_samples(model, pos, nor, base, dir, {}, {}, 150, 300, pairs, nominal)[0], 0);
}

}  // namespace
}  // namespace sprayplan
