// The up-front estimate of a run (budget.h): its counts against what the planner then makes, and
// the refusals with their exit kinds.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <string>

#include "sprayplan/budget.h"
#include "sprayplan/error.h"
#include "sprayplan/planner.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

/// check_budget's error kind and message; fails the test when it does not throw.
std::pair<ErrorKind, std::string> refusal(const Mesh& mesh, const PlanOptions& o) {
  try {
    check_budget(mesh, build_topology(mesh), o);
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    return {e.kind(), e.what()};
  }
  ADD_FAILURE() << "check_budget did not refuse";
  return {ErrorKind::kUsage, ""};
}

TEST(Budget, CountsMatchWhatThePlannerMakes) {
  const Mesh mesh = test::grid_plane(120, 80, 4);
  PlanOptions o;
  o.dense_factor = 2;
  o.turk_iterations = 5;
  const BudgetEstimate b = estimate_budget(mesh, build_topology(mesh), o);
  EXPECT_NEAR(b.area_mm2, 9600, 1e-6);
  EXPECT_NEAR(b.boundary_mm, 400, 1e-6);
  EXPECT_NEAR(b.strip_area_mm2, 400 * o.footprint_radius_mm(), 1e-6);
  EXPECT_EQ(b.samples, std::round(9600 / (4.2 * 4.2)));
  EXPECT_EQ(b.dense_samples, std::round(4 * 9600 / (4.2 * 4.2)));
  const PlanSetup s = prepare_plan(mesh, o);
  // Turk places exactly round(area / spacing²).
  EXPECT_EQ(b.samples, s.result.samples.points.size());
  // The strip's real area has round corners and no overlap: the estimate is within 15 %, and so
  // are the guns of the finest level (some may be dropped later as inadmissible).
  EXPECT_NEAR(b.strip_area_mm2, s.result.strip_area_mm2, 0.15 * s.result.strip_area_mm2);
  double guns_placed = 0, guns_all = 0;
  // What Turk placed per level, before admissibility drops any.
  ASSERT_EQ(s.result.admissibility.size(), s.levels.size());
  for (const AdmissibilitySummary& a : s.result.admissibility) {
    guns_all += a.guns;
    guns_placed = a.guns;
  }
  EXPECT_NEAR(b.guns_finest, guns_placed, 0.15 * guns_placed);
  EXPECT_NEAR(b.guns_all_levels, guns_all, 0.15 * guns_all);
  // Each point sees the finest guns within d_max · tan γ.
  const double r = o.distance_max_mm * std::tan(o.deposition.opening_angle_deg * M_PI / 180);
  EXPECT_NEAR(b.guns_per_footprint, M_PI * r * r / (4.7 * 4.7), 1e-9);
  EXPECT_GT(b.bytes, 48e6);
  EXPECT_LT(b.bytes, 200e6);
}

TEST(Budget, TooFewSamplesOrNoGunIsAnInputError) {
  PlanOptions o;
  const auto [kind, why] = refusal(test::grid_plane(2.9, 2.9, 1), o);
  EXPECT_EQ(kind, ErrorKind::kInput);
  EXPECT_NE(why.find("too small for the sample spacing"), std::string::npos) << why;
  EXPECT_NE(why.find("8.41 mm²"), std::string::npos) << why;
  EXPECT_NE(why.find("--sample-spacing 4.2"), std::string::npos) << why;
  // 20 samples are enough: a plate just above that passes.
  const double side = 4.2 * std::sqrt(kMinimumSamples + 1);
  EXPECT_NO_THROW(check_budget(test::grid_plane(side, side, 2), build_topology(test::grid_plane(side, side, 2)), o));
  o.solver = SolverKind::kNone;
  EXPECT_EQ(refusal(test::grid_plane(10, 10, 2), o).first, ErrorKind::kInput);  // 6 samples
  // Samples enough, but no gun: a small closed part (no strip) at a coarse gun spacing.
  PlanOptions fine;
  fine.sample_spacing_mm = 0.5;
  fine.extend_boundary_mm = 0;
  fine.levels = 1;
  fine.gun_spacing_mm = 16;
  const auto [gk, gwhy] = refusal(test::grid_plane(5, 5, 1), fine);
  EXPECT_EQ(gk, ErrorKind::kInput);
  EXPECT_NE(gwhy.find("too small for the gun spacing"), std::string::npos) << gwhy;
}

TEST(Budget, SmallerThanOneFootprintWarns) {
  PlanOptions o;
  const BudgetEstimate small =
      check_budget(test::grid_plane(25, 25, 2), build_topology(test::grid_plane(25, 25, 2)), o);
  ASSERT_EQ(small.warnings.size(), 1u);
  EXPECT_NE(small.warnings[0].find("less than one spray footprint (2R = 32.3 mm)"), std::string::npos)
      << small.warnings[0];
  const BudgetEstimate big = check_budget(test::grid_plane(40, 40, 2), build_topology(test::grid_plane(40, 40, 2)), o);
  EXPECT_TRUE(big.warnings.empty());
}

TEST(Budget, CountsBeyondAnIndexAreRefusedNamingTheCause) {
  const Mesh plate = test::grid_plane(200, 200, 10);
  PlanOptions o;
  o.sample_spacing_mm = 0.002;  // 1e10 samples
  const auto [kind, why] = refusal(plate, o);
  EXPECT_EQ(kind, ErrorKind::kUsage);
  EXPECT_NE(why.find("--sample-spacing makes 1e10 samples"), std::string::npos) << why;
  // A part that overflows at the default densities is the part's fault: 3e5 m on a side.
  const Mesh absurd = test::grid_plane(3e8, 3e8, 1e8);
  const auto [akind, awhy] = refusal(absurd, PlanOptions{});
  EXPECT_EQ(akind, ErrorKind::kInput);
  EXPECT_NE(awhy.find("too large to plan"), std::string::npos) << awhy;
  EXPECT_NE(awhy.find("even at the default densities"), std::string::npos) << awhy;
}

TEST(Budget, MoreMemoryThanAvailableIsAnEnvironmentError) {
  const Mesh plate = test::grid_plane(200, 200, 10);
  PlanOptions o;
  o.sample_spacing_mm = 0.01;  // 4e8 samples, each seeing 66 guns: terabytes
  const auto [kind, why] = refusal(plate, o);
  EXPECT_EQ(kind, ErrorKind::kEnvironment);
  EXPECT_NE(why.find("of memory"), std::string::npos) << why;
  EXPECT_NE(why.find("is available ("), std::string::npos) << why;
  EXPECT_NE(why.find("raise --sample-spacing"), std::string::npos) << why;
  // A wide cone fills every footprint with guns: that option is named.
  PlanOptions wide;
  wide.deposition.opening_angle_deg = 88;
  wide.levels = 1;
  const BudgetEstimate w = estimate_budget(plate, build_topology(plate), wide);
  EXPECT_GT(w.guns_per_footprint,
            100 * estimate_budget(plate, build_topology(plate), PlanOptions{}).guns_per_footprint / 2);
  EXPECT_GT(w.bytes, 1e9);
}

TEST(Budget, TheAddressSpaceLimitCountsAsAvailableMemory) {
  // In a child, so that the limit does not bind the other tests.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const rlimit as{rlim_t{3} << 30, rlim_t{3} << 30};
    setrlimit(RLIMIT_AS, &as);
    const AvailableMemory m = available_memory();
    const bool ok = m.bytes > 0 && m.bytes < 3.0 * (1u << 30) && m.source.find("ulimit -v") != std::string::npos;
    // The 88° cone on the plate needs several GB: refused, naming the option.
    PlanOptions wide;
    wide.deposition.opening_angle_deg = 88;
    wide.levels = 1;
    const Mesh plate = test::grid_plane(200, 200, 10);
    bool refused = false;
    try {
      check_budget(plate, build_topology(plate), wide);
    } catch (const Error& e) {
      refused =
          e.kind() == ErrorKind::kEnvironment && std::string(e.what()).find("--opening-angle 88") != std::string::npos;
    }
    _exit(ok && refused ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

}  // namespace
}  // namespace sprayplan
