#include <gtest/gtest.h>

#include "sprayplan/solver.h"
#include "test_problems.h"

namespace sprayplan {
namespace {

struct Start {
  Eigen::VectorXd d, t;
};

Start paper_start(const Objective& obj) {
  Start s;
  s.d = Eigen::VectorXd::Constant(obj.num_guns(), 48.75);
  s.t = Eigen::VectorXd::Constant(obj.num_guns(), obj.best_common_time(s.d));
  return s;
}

TEST(Descent, FirstStepIsTheSpecRule) {
  // One iteration by hand: v_k = (M/M_k)·∂Z/∂x_k, Δd = −α Z v_d/|v_d|², Δt = −α Z v_t/|v_t|²,
  // with α = 1 when that lowers Z (it does from the paper's start).
  const test::SmallProblem p = test::small_plane(60, 4, 6);
  Objective obj = test::make_objective(p);
  Start s = paper_start(obj);
  obj.hold_means(s.d, s.t);
  Eigen::VectorXd gd, gt;
  std::vector<Index> mk;
  const double z = obj.evaluate(s.d, s.t, &gd, &gt, &mk).z;
  const double m = obj.num_samples();
  Eigen::VectorXd vd(gd.size()), vt(gt.size());
  for (Index j = 0; j < gd.size(); ++j) {
    ASSERT_GT(mk[j], 0);
    vd[j] = m / mk[j] * gd[j];
    vt[j] = m / mk[j] * gt[j];
  }
  const Eigen::VectorXd d1 = (s.d - z / vd.squaredNorm() * vd).cwiseMax(32.5).cwiseMin(65.0);
  const Eigen::VectorXd t1 = (s.t - z / vt.squaredNorm() * vt).cwiseMax(0.0);
  ASSERT_LT(obj.evaluate(d1, t1).z, z);

  SolverOptions opt;
  opt.kind = SolverKind::kDescent;
  opt.max_iterations = 1;
  const SolverSummary sum = minimise(obj, s.d, s.t, Bounds{}, opt);
  EXPECT_EQ(sum.iterations, 1);
  EXPECT_EQ(sum.termination, Termination::kMaxIterations);
  EXPECT_NEAR((s.d - d1).cwiseAbs().maxCoeff(), 0.0, 1e-12);
  EXPECT_NEAR((s.t - t1).cwiseAbs().maxCoeff(), 0.0, 1e-15);
}

TEST(Descent, DecreasesMonotonicallyAndSaysWhyItStopped) {
  const test::SmallProblem p = test::small_plane(60, 4, 6);
  Objective obj = test::make_objective(p);
  Start s = paper_start(obj);
  SolverOptions opt;
  opt.kind = SolverKind::kDescent;
  opt.max_iterations = 60;
  const SolverSummary sum = minimise(obj, s.d, s.t, Bounds{}, opt);
  ASSERT_EQ(sum.history.size(), static_cast<size_t>(sum.iterations) + 1);
  for (size_t k = 1; k < sum.history.size(); ++k) EXPECT_LT(sum.history[k], sum.history[k - 1]);
  EXPECT_LT(sum.final.z, 0.5 * sum.initial.z);
  EXPECT_EQ(sum.termination, Termination::kMaxIterations);
  EXPECT_GE(s.d.minCoeff(), 32.5);
  EXPECT_LE(s.d.maxCoeff(), 65.0);
  EXPECT_GE(s.t.minCoeff(), 0.0);
  EXPECT_NE(sum.brief().find("iteration limit"), std::string::npos);

  // A tolerance it cannot miss stops it as stalled.
  opt.relative_decrease = 0.5;
  opt.max_iterations = 500;
  const SolverSummary stalled = minimise(obj, s.d, s.t, Bounds{}, opt);
  EXPECT_EQ(stalled.termination, Termination::kStalled);
  EXPECT_EQ(stalled.iterations, opt.window);
}

TEST(Descent, TimeBlockAloneKeepsDistancesAndHonoursUpperBounds) {
  const test::SmallProblem p = test::small_plane(60, 4, 6);
  Objective obj = test::make_objective(p);
  Start s = paper_start(obj);
  const Eigen::VectorXd d0 = s.d;
  Bounds b;
  b.t_max = s.t * 1.001;  // c_i ≤ 1 of the hierarchy's correction
  SolverOptions opt;
  opt.kind = SolverKind::kDescent;
  opt.move_distance = false;
  opt.max_iterations = 30;
  minimise(obj, s.d, s.t, b, opt);
  EXPECT_EQ(s.d, d0);
  EXPECT_LE((s.t - b.t_max).maxCoeff(), 0.0);
}

TEST(Lbfgsb, ReachesALowerObjectiveThanTheDescentInTheSameIterations) {
  const test::SmallProblem p = test::small_plane(80, 4, 6);
  Objective obj = test::make_objective(p);
  Start a = paper_start(obj), b = a;
  SolverOptions opt;
  opt.max_iterations = 100;
  opt.kind = SolverKind::kDescent;
  const SolverSummary descent = minimise(obj, a.d, a.t, Bounds{}, opt);
  opt.kind = SolverKind::kLbfgsb;
  const SolverSummary lbfgsb = minimise(obj, b.d, b.t, Bounds{}, opt);
  EXPECT_LT(lbfgsb.final.z, descent.final.z);
  EXPECT_GE(b.d.minCoeff(), 32.5);
  EXPECT_LE(b.d.maxCoeff(), 65.0);
  EXPECT_GE(b.t.minCoeff(), 0.0);
  // The reported final terms are those of the returned point.
  obj.hold_means(a.d, a.t);  // any means: compare like with like below
  EXPECT_NEAR(lbfgsb.final.z, lbfgsb.history.back(), 1e-15);
}

TEST(Lbfgsb, ConvergedPointHasASmallProjectedGradient) {
  const test::SmallProblem p = test::small_plane(50, 5, 8);
  Objective obj = test::make_objective(p);
  Start s = paper_start(obj);
  SolverOptions opt;
  opt.kind = SolverKind::kLbfgsb;
  opt.max_iterations = 5000;
  opt.relative_decrease = 1e-12;
  const SolverSummary sum = minimise(obj, s.d, s.t, Bounds{}, opt);
  Eigen::VectorXd gd, gt;
  obj.evaluate(s.d, s.t, &gd, &gt);
  // Projected gradient relative to the initial gradient scale.
  Eigen::VectorXd gd0, gt0;
  Start s0 = paper_start(obj);
  obj.evaluate(s0.d, s0.t, &gd0, &gt0);
  double worst = 0;
  for (Index j = 0; j < gd.size(); ++j) {
    const bool held_low = s.d[j] <= 32.5 && gd[j] > 0, held_high = s.d[j] >= 65 && gd[j] < 0;
    if (!held_low && !held_high) worst = std::max(worst, std::abs(gd[j]) * s.d.mean());
    if (!(s.t[j] <= 0 && gt[j] > 0)) worst = std::max(worst, std::abs(gt[j]) * s.t.mean());
  }
  const double scale = std::max(gd0.cwiseAbs().maxCoeff() * 48.75, gt0.cwiseAbs().maxCoeff() * s0.t.mean());
  EXPECT_LT(worst, 1e-3 * scale) << sum.brief();
  EXPECT_LT(sum.final.z, 0.5 * sum.initial.z);
}

// The projected subspace step (lbfgs_subspace_iterations 0, the default) and LBFGSpp's
// active-set loop (10) reach the same objective when many times sit at their bounds, and
// both stay inside them; the option reaches LBFGSpp (the paths differ).
TEST(Lbfgsb, ProjectedSubspaceStepMatchesTheActiveSetLoopAtTheBounds) {
  const test::SmallProblem p = test::small_plane(80, 4, 6);
  Objective obj = test::make_objective(p);
  Start a = paper_start(obj);
  // Times capped below the common time that covers the plane: most guns end at their cap. The
  // start, at half that time, is inside the box.
  Bounds narrow;
  narrow.t_max = Eigen::VectorXd::Constant(obj.num_guns(), 0.9 * a.t[0]);
  a.t *= 0.5;
  Start b = a;
  SolverOptions opt;
  opt.kind = SolverKind::kLbfgsb;
  opt.max_iterations = 300;
  opt.relative_decrease = 1e-10;
  EXPECT_EQ(opt.lbfgs_subspace_iterations, 0);
  const SolverSummary projected = minimise(obj, a.d, a.t, narrow, opt);
  opt.lbfgs_subspace_iterations = 10;
  const SolverSummary loop = minimise(obj, b.d, b.t, narrow, opt);
  Index at_bounds = 0;
  for (Index j = 0; j < a.t.size(); ++j) at_bounds += a.t[j] >= narrow.t_max[j] * (1 - 1e-9);
  EXPECT_GT(at_bounds, a.t.size() / 4) << "the bounds must bind for this test to say anything";
  for (const Start* s : {&a, &b}) {
    EXPECT_GE(s->d.minCoeff(), 32.5);
    EXPECT_LE(s->d.maxCoeff(), 65.0);
    EXPECT_GE(s->t.minCoeff(), 0.0);
    EXPECT_LE((s->t - narrow.t_max).maxCoeff(), 0.0);
  }
  EXPECT_LT(projected.final.z, 0.5 * projected.initial.z);
  EXPECT_NEAR(projected.final.z / loop.final.z, 1.0, 0.02) << projected.brief() << " / " << loop.brief();
  EXPECT_GT((a.d - b.d).cwiseAbs().maxCoeff() + (a.t - b.t).cwiseAbs().maxCoeff(), 1e-9);
  SolverOptions bad;
  bad.lbfgs_subspace_iterations = -1;
  std::string why;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("lbfgs_subspace_iterations"), std::string::npos);
}

// Gauss–Newton reaches L-BFGS-B's converged objective (the reference) within a few iterations
// and a small fraction of its evaluations, inside the bounds, and with a small projected gradient.
TEST(GaussNewton, ReachesTheConvergedObjectiveInFewEvaluations) {
  const test::SmallProblem p = test::small_plane(60, 4, 6);
  Objective obj = test::make_objective(p);
  Start ref = paper_start(obj), gn = ref;
  SolverOptions opt;
  opt.kind = SolverKind::kLbfgsb;
  opt.max_iterations = 5000;
  opt.relative_decrease = 1e-12;
  const SolverSummary reference = minimise(obj, ref.d, ref.t, Bounds{}, opt);
  opt.kind = SolverKind::kGaussNewton;
  opt.max_iterations = 50;
  opt.relative_decrease = 1e-6;
  std::vector<double> seen;
  opt.callback = [&](const IterationRecord& r) {
    seen.push_back(r.terms.z);
    return true;
  };
  obj.hold_means(paper_start(obj).d, paper_start(obj).t);
  const SolverSummary sum = minimise(obj, gn.d, gn.t, Bounds{}, opt);
  // Both hold the means of the same start, so their Z compare.
  EXPECT_LT(sum.final.z, reference.final.z * (1 + 2e-3)) << sum.brief() << " / " << reference.brief();
  EXPECT_LT(sum.evaluations * 5, reference.evaluations) << sum.brief() << " / " << reference.brief();
  EXPECT_GT(sum.products, 0);
  EXPECT_GE(gn.d.minCoeff(), 32.5);
  EXPECT_LE(gn.d.maxCoeff(), 65.0);
  EXPECT_GE(gn.t.minCoeff(), 0.0);
  ASSERT_EQ(seen.size(), static_cast<size_t>(sum.iterations));
  for (size_t k = 1; k < seen.size(); ++k) EXPECT_LT(seen[k], seen[k - 1]);
  EXPECT_DOUBLE_EQ(sum.final.z, obj.evaluate(gn.d, gn.t).z);
  EXPECT_TRUE(sum.termination == Termination::kConverged || sum.termination == Termination::kStalled)
      << termination_name(sum.termination);
}

TEST(GaussNewton, TimeBlockAloneIsSolvedInOneStepAndHonoursUpperBounds) {
  // Z is quadratic in t: with the distances held, one exact step (enough CG iterations) lands on
  // the minimum, so the second iteration has nothing left to gain.
  const test::SmallProblem p = test::small_plane(50, 5, 8);
  Objective obj = test::make_objective(p);
  Start s = paper_start(obj);
  const Eigen::VectorXd d0 = s.d;
  SolverOptions opt;
  opt.kind = SolverKind::kGaussNewton;
  opt.move_distance = false;
  opt.cg_max_iterations = 500;
  opt.cg_tolerance = 1e-10;
  opt.damping = 0;
  opt.relative_decrease = 1e-9;
  Bounds b;
  b.t_max = Eigen::VectorXd::Constant(obj.num_guns(), 1e9);
  const SolverSummary free = minimise(obj, s.d, s.t, b, opt);
  EXPECT_EQ(s.d, d0);
  EXPECT_LE(free.iterations, 3) << free.brief();
  Start c = paper_start(obj);
  b.t_max = Eigen::VectorXd::Constant(obj.num_guns(), 0.9 * c.t[0]);
  c.t = c.t.cwiseMin(b.t_max);
  minimise(obj, c.d, c.t, b, opt);
  EXPECT_LE((c.t - b.t_max).maxCoeff(), 0.0);
  EXPECT_GE(c.t.minCoeff(), 0.0);
}

TEST(Solver, NamesAndOptions) {
  EXPECT_EQ(parse_solver("gauss-newton"), SolverKind::kGaussNewton);
  EXPECT_EQ(solver_name(SolverKind::kGaussNewton), "gauss-newton");
  EXPECT_EQ(parse_solver("lbfgsb"), SolverKind::kLbfgsb);
  EXPECT_EQ(parse_solver("descent"), SolverKind::kDescent);
  EXPECT_EQ(parse_solver("none"), SolverKind::kNone);
  EXPECT_FALSE(parse_solver("newton"));
  std::string why;
  EXPECT_TRUE(SolverOptions{}.validate(&why));
  SolverOptions bad;
  bad.window = 0;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("window"), std::string::npos);
  SolverOptions bad_cg;
  bad_cg.cg_tolerance = 1;
  EXPECT_FALSE(bad_cg.validate(&why));
  EXPECT_NE(why.find("cg_tolerance"), std::string::npos);
}

}  // namespace
}  // namespace sprayplan
