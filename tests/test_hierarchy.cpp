#include <gtest/gtest.h>

#include "sprayplan/hierarchy.h"
#include "sprayplan/planner.h"
#include "sprayplan/shapes.h"
#include "test_problems.h"

namespace sprayplan {
namespace {

TEST(Hierarchy, TransferIsShepardOverTheNearestCoarseGuns) {
  const test::SmallProblem coarse = test::small_plane(60, 6, 9, 1), fine = test::small_plane(60, 6, 6, 2);
  const Index nc = coarse.guns.size(), nf = fine.guns.size();
  // Constant fields come through exactly; a linear one nearly (inverse-distance weights).
  Eigen::VectorXd d(nc), t = Eigen::VectorXd::Constant(nc, 0.25), d2, t2;
  for (Index j = 0; j < nc; ++j) d[j] = 40 + 0.1 * coarse.guns.base(j, 0);
  transfer_level(coarse.guns.base, d, t, fine.guns.base, d2, t2);
  ASSERT_EQ(d2.size(), nf);
  EXPECT_NEAR((t2.array() - 0.25).abs().maxCoeff(), 0.0, 1e-15);
  for (Index j = 0; j < nf; ++j) EXPECT_NEAR(d2[j], 40 + 0.1 * fine.guns.base(j, 0), 0.6);
  // The first neighbour dominates when a fine gun sits on a coarse one.
  Eigen::VectorXd d3, t3;
  transfer_level(coarse.guns.base, d, t, coarse.guns.base, d3, t3);
  EXPECT_NEAR((d3 - d).cwiseAbs().maxCoeff(), 0.0, 1e-12);
}

PlanOptions coarse_options(SolverKind solver, int levels, int wls) {
  PlanOptions o;
  o.sample_spacing_mm = 6;
  o.gun_spacing_mm = 6;
  o.levels = levels;
  o.solver = solver;
  o.wls_rounds = wls;
  o.dense_factor = 0;
  o.turk_iterations = 20;
  return o;
}

// The planner refuses parts without samples up front (budget.h); the solver underneath must
// still survive them, and levels without guns, rather than read past an empty vector.
TEST(Hierarchy, NoSamplesOrNoGunsDoNotCrash) {
  const test::SmallProblem p = test::small_plane(60, 6, 9, 1);
  const DepositionModel model(DepositionOptions{});
  const VisibilityFn none = [](const GunLevel& level, const Eigen::VectorXd&, VisibilitySummary*) {
    PairSet pairs;
    pairs.offsets.assign(static_cast<std::size_t>(level.size()) + 1, 0);
    return pairs;
  };
  const Points no_points(0, 3);
  const Eigen::VectorXd no_target(0);
  const std::vector<std::uint8_t> no_flags;
  for (const SolverKind kind : {SolverKind::kLbfgsb, SolverKind::kDescent, SolverKind::kNone}) {
    HierarchyOptions h = coarse_options(kind, 1, 2).hierarchy();
    // Guns but no samples.
    const HierarchyResult a = solve_hierarchy(model, {no_points, no_points, no_target, no_flags}, {p.guns}, none, h);
    EXPECT_EQ(a.guns.size(), p.guns.size());
    EXPECT_TRUE(a.guns.time_s.allFinite());
    // Samples but a level without guns.
    GunLevel empty;
    empty.spacing_mm = 9;
    empty.base.resize(0, 3);
    empty.direction.resize(0, 3);
    const std::vector<std::uint8_t> interior(static_cast<std::size_t>(p.samples.size()), 1);
    const HierarchyResult b =
        solve_hierarchy(model, {p.samples.position, p.samples.normal, p.target, interior}, {empty}, none, h);
    EXPECT_EQ(b.guns.size(), 0);
    // A judge set without points (or with none reachable) leaves the rounds to the samples.
    const JudgeSet nobody{no_points, no_points, no_target, no_flags, none};
    const HierarchyResult c = solve_hierarchy(model, {p.samples.position, p.samples.normal, p.target, interior},
                                              {p.guns}, none, h, {}, nullptr, &nobody);
    EXPECT_EQ(c.guns.size(), p.guns.size());
    for (const WlsRound& w : c.wls) EXPECT_FALSE(w.judged_apart);
  }
}

TEST(Hierarchy, LevelsAreSolvedCoarseToFineWithTheCorrectionsReported) {
  const PlanResult r = plan(generate_shape(Shape::kPlane), coarse_options(SolverKind::kLbfgsb, 2, 0));
  ASSERT_EQ(r.hierarchy.levels.size(), 2u);
  const LevelReport& c = r.hierarchy.levels[0];
  const LevelReport& f = r.hierarchy.levels[1];
  EXPECT_GT(c.initial_time_s, 0);
  EXPECT_NEAR(f.transfer_scale, static_cast<double>(c.guns) / f.guns, 1e-12);
  EXPECT_NEAR(f.transfer_scale, 0.5, 0.05);  // density halves per level
  EXPECT_GT(f.global_correction, 0.8);
  EXPECT_LT(f.global_correction, 1.25);
  EXPECT_GT(f.correction.iterations, 0);
  // The finer level starts far better than the coarse one did: the transfer carries the solution.
  EXPECT_LT(f.solve.initial.z, 0.2 * c.solve.initial.z);
  EXPECT_LT(f.solve.final.z, f.solve.initial.z);
  EXPECT_EQ(r.guns.size(), f.guns);
}

TEST(Hierarchy, WeightedRoundsLowerTheHillsMaximumError) {
  // Fig. 5: plain least squares smooths the hill out; the weighted rounds bring the maximum at
  // the samples down (judged at the samples, as the paper does).
  PlanOptions o = coarse_options(SolverKind::kLbfgsb, 2, 3);
  o.wls_judge_factor = 0;
  const PlanResult r = plan(generate_shape(Shape::kHill), o);
  ASSERT_GE(r.hierarchy.wls.size(), 2u);
  const double plain = r.hierarchy.wls[0].interior_max_abs_rel_error;
  const double kept = r.hierarchy.wls[static_cast<size_t>(r.hierarchy.kept_round)].interior_max_abs_rel_error;
  EXPECT_GT(r.hierarchy.kept_round, 0);
  EXPECT_LT(kept, 0.9 * plain);
  EXPECT_NEAR(r.samples.inner.max_abs_rel_error, kept, 0.2 * kept);  // the kept round is what is reported
}

TEST(Hierarchy, WeightedRoundsJudgedBetweenTheSamplesKeepTheRoundBestThere) {
  // The rounds lower the maximum at the samples (above); between them it may grow (the hat:
  // hierarchy.h, JudgeSet). Judged on an independent point set, the round kept is the one best
  // there, and the dense set is drawn independently of both.
  PlanOptions paper = coarse_options(SolverKind::kLbfgsb, 2, 3);
  paper.dense_factor = 2;
  paper.wls_judge_factor = 0;
  PlanOptions judged = paper;
  judged.wls_judge_factor = 1.5;
  const Mesh hill = generate_shape(Shape::kHill);
  const PlanResult a = plan(hill, paper), b = plan(hill, judged);
  ASSERT_GE(a.hierarchy.wls.size(), 2u);
  EXPECT_FALSE(a.hierarchy.wls[0].judged_apart);
  ASSERT_GE(b.hierarchy.wls.size(), 2u);
  for (const WlsRound& w : b.hierarchy.wls) EXPECT_TRUE(w.judged_apart);
  // The kept round is the last one before the judge's maximum stopped improving.
  const auto& rounds = b.hierarchy.wls;
  const size_t kept = static_cast<size_t>(b.hierarchy.kept_round);
  for (size_t k = 0; k < rounds.size(); ++k)
    EXPECT_LE(rounds[kept].interior_max_abs_rel_error, rounds[k].interior_max_abs_rel_error) << "round " << k;
  // The judge's figures are not the samples': round 0's differs from what the samples say.
  EXPECT_NE(rounds[0].interior_max_abs_rel_error, a.hierarchy.wls[0].interior_max_abs_rel_error);
  // Here the judge stops where the paper's rule goes on (the hill's rounds fit the samples), and
  // at the samples the paper's rule then wins its own measure. Whether it wins between them is
  // the benchmark's question (bench/real_parts.sh): at these densities both are within 0.1 %.
  EXPECT_LT(b.hierarchy.kept_round, a.hierarchy.kept_round);
  EXPECT_LT(a.samples.inner.max_abs_rel_error, b.samples.inner.max_abs_rel_error);
  EXPECT_NEAR(b.dense.inner.mean_abs_rel_error, a.dense.inner.mean_abs_rel_error, 0.001);
}

TEST(Hierarchy, HierarchicalDescentEndsAtOrBelowPlainDescentOnTheHill) {
  // Fig. 4 bottom, at test densities: the same descent, with and without coarser levels.
  PlanOptions o = coarse_options(SolverKind::kDescent, 3, 0);
  o.max_iterations = 150;
  const PlanResult h = plan(generate_shape(Shape::kHill), o);
  o.levels = 1;
  const PlanResult p = plan(generate_shape(Shape::kHill), o);
  EXPECT_LE(h.hierarchy.levels.back().solve.final.z, p.hierarchy.levels.back().solve.final.z);
}

TEST(Hierarchy, OptionsValidate) {
  std::string why;
  EXPECT_TRUE(HierarchyOptions{}.validate(&why));
  HierarchyOptions bad;
  bad.wls_weight_min = 2;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("wls"), std::string::npos);
}

}  // namespace
}  // namespace sprayplan
