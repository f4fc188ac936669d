// Admissible guns (SPEC §2): the free length along the gun's axis, the clearance ball, the
// longest admissible run, and what the planner does with them.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sprayplan/admissible.h"
#include "sprayplan/planner.h"
#include "sprayplan/surface_query.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

/// A plate in z = 0 and a lip (a horizontal square sheet) at z = 40 over x ∈ [0, 60].
Mesh plate_with_lip() {
  Mesh plate = test::grid_plane(200, 100, 5);
  Mesh lip = test::grid_plane(60, 100, 5);
  for (Index v = 0; v < lip.num_vertices(); ++v) lip.vertices(v, 0) += 30, lip.vertices(v, 2) = 40;
  return test::joined(plate, lip);
}

TEST(SurfaceQuery, DistanceMatchesBruteForceClosestPoints) {
  const Mesh m = test::welded(test::box({-20, -10, -5}, {20, 10, 5}, 4));
  const SurfaceQuery q(m);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-40, 40);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    double best = 1e300;
    for (Index f = 0; f < m.num_faces(); ++f)
      best = std::min(best, (closest_point_on_triangle(p, m.corner(f, 0), m.corner(f, 1), m.corner(f, 2)) - p).norm());
    EXPECT_NEAR(q.distance(p, 1000), best, 1e-4 * (1 + best));
  }
  // The box's faces are 10 mm apart in z: from the centre every face is at least 5 mm away.
  EXPECT_NEAR(q.distance({0, 0, 0}, 100), 5, 1e-5);
  EXPECT_NEAR(q.first_hit({0, 0, 0}, {0, 0, 1}, 0, 100), 5, 1e-5);
  EXPECT_EQ(q.crossings({0, 0, 0}, Eigen::Vector3d(0.01, 0.02, 1).normalized(), 0), 1);
  EXPECT_EQ(q.crossings({0, 0, -50}, Eigen::Vector3d(0.01, 0.02, 1).normalized(), 0), 2);
}

TEST(Admissible, GunsUnderALipAreDroppedOrShortenedByTheRule) {
  const Mesh m = plate_with_lip();
  const SurfaceQuery q(m);
  Points base(4, 3), dir(4, 3);
  base << 30, 0, 0,  // under the lip: free length 40, 40 − 15 < d_min
      -25, 0, 0,     // 25 mm off the lip's edge: everything free
      -5, 0, 0,      // 5 mm off: the edge at z = 40 passes within 15 mm for |d − 40| < √200
      0, 0, 40;      // on the lip's top, looking up
  for (int j = 0; j < 4; ++j) dir.row(j) << 0, 0, 1;
  AdmissibilityOptions o;  // [32.5, 65], clearance 15
  AdmissibilitySummary sum;
  const DistanceIntervals iv = admissible_intervals(q, base, dir, o, &sum);
  EXPECT_GT(iv.lo_mm[0], iv.hi_mm[0]);
  EXPECT_DOUBLE_EQ(iv.lo_mm[1], 32.5);
  EXPECT_DOUBLE_EQ(iv.hi_mm[1], 65);
  // The longest run starts where the lip's edge is 15 mm away again: d = 40 + √200.
  EXPECT_NEAR(iv.lo_mm[2], 40 + std::sqrt(200.0), 0.06);
  EXPECT_GE(iv.lo_mm[2], 40 + std::sqrt(200.0) - 1e-6);  // conservative: never inside the ball
  EXPECT_DOUBLE_EQ(iv.hi_mm[2], 65);
  EXPECT_DOUBLE_EQ(iv.lo_mm[3], 32.5);
  EXPECT_DOUBLE_EQ(iv.hi_mm[3], 65);
  EXPECT_EQ(sum.dropped, 1);
  EXPECT_EQ(sum.shortened, 1);
  EXPECT_EQ(admissible_guns(iv), (std::vector<Index>{1, 2, 3}));
}

TEST(Admissible, AWallAheadShortensTheInterval) {
  // A ceiling at z = 60 over a floor: ℓ = 60, so hi = 60 − c.
  Mesh floor = test::grid_plane(100, 100, 10);
  Mesh ceiling = floor;
  for (Index v = 0; v < ceiling.num_vertices(); ++v) ceiling.vertices(v, 2) = 60;
  flip_orientation(ceiling);
  const SurfaceQuery q(test::joined(floor, ceiling));
  Points base(1, 3), dir(1, 3);
  base << 1, 2, 0;
  dir << 0, 0, 1;
  for (double c : {0.0, 5.0, 20.0}) {
    AdmissibilityOptions o;
    o.clearance_mm = c;
    const DistanceIntervals iv = admissible_intervals(q, base, dir, o);
    EXPECT_DOUBLE_EQ(iv.lo_mm[0], 32.5) << c;
    EXPECT_NEAR(iv.hi_mm[0], std::min(65.0, 60 - c), 1e-4) << c;
  }
  AdmissibilityOptions bad;
  bad.clearance_mm = 40;
  std::string why;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("clearance_mm"), std::string::npos);
}

TEST(Admissible, GunsOfAnInsideOutSolidAllStandInTheMaterial) {
  // A 100 mm cube with its normals inward: every gun would stand inside it.
  Mesh cube = test::welded(test::box({0, 0, 0}, {100, 100, 100}, 10));
  flip_orientation(cube);
  const SurfaceQuery q(cube);
  const Points fn = face_normals(cube);
  Points base(cube.num_faces(), 3);
  for (Index f = 0; f < cube.num_faces(); ++f)
    base.row(f) = (cube.corner(f, 0) + cube.corner(f, 1) + cube.corner(f, 2)) / 3;
  AdmissibilitySummary sum;
  admissible_intervals(q, base, fn, AdmissibilityOptions{}, &sum);
  // Inside a 100 mm cube a gun at d ∈ [32.5, 65] is within 15 mm of a wall only near the
  // faces' rims; the centre guns are free but stand in the material: the ray test cannot
  // tell that the cube is the part. That is the orientation's job (test_orientation.cpp);
  // here the clearance drops the guns near the rims.
  EXPECT_GT(sum.dropped + sum.shortened, 0);
}

PlanOptions lip_options() {
  PlanOptions o;
  o.sample_spacing_mm = 6;
  o.gun_spacing_mm = 7;
  o.levels = 2;
  o.dense_factor = 0;
  o.max_iterations = 60;
  o.wls_rounds = 1;
  return o;
}

TEST(PlanAdmissible, WithoutTiltNoGunCrossesThePartAndTheShadowIsApart) {
  const Mesh m = plate_with_lip();
  PlanOptions o = lip_options();
  o.max_tilt_deg = 0;
  const PlanResult r = plan(m, o);
  ASSERT_GT(r.guns.size(), 0);
  ASSERT_EQ(r.guns.interval.size(), r.guns.size());
  const SurfaceQuery q(r.mesh);
  const Points g = r.guns.positions();
  for (Index j = 0; j < r.guns.size(); ++j) {
    const Eigen::Vector3d b = r.guns.base.row(j), n = r.guns.direction.row(j);
    const double d = r.guns.distance_mm[j];
    EXPECT_LE(r.guns.interval.lo_mm[j], d + 1e-9);
    EXPECT_GE(r.guns.interval.hi_mm[j], d - 1e-9);
    EXPECT_FALSE(q.first_hit(b, n, 0.01, d) < d) << "gun " << j << " stands behind a wall";
    EXPECT_GE(q.distance(g.row(j).transpose(), 100), o.clearance_mm - 0.06) << "gun " << j;
  }
  EXPECT_GT(r.admissibility.back().dropped, 0);
  // Under the lip (x in [10, 50], 40 mm below it) no gun reaches: those samples are apart.
  EXPECT_GT(r.samples.unreachable, 0);
  for (Index i = 0; i < r.samples.points.size(); ++i) {
    const auto p = r.samples.points.position.row(i);
    if (p(2) < 1 && p(0) > 20 && p(0) < 40 && std::abs(p(1)) < 30) {
      EXPECT_EQ(r.samples.reachable[i], 0) << "sample " << i << " at " << p;
    }
  }
  // The lip's top used to get five times the target from guns standing under it.
  double worst_top = 0;
  for (Index i = 0; i < r.samples.points.size(); ++i)
    if (r.samples.points.position(i, 2) > 39 && r.samples.points.normal(i, 2) > 0.9 &&
        r.samples.points.position(i, 0) > 15 && r.samples.points.position(i, 0) < 45 && r.samples.interior[i])
      worst_top = std::max(worst_top, r.samples.rel_error[i]);
  EXPECT_LT(worst_top, 0.15);
  // The statistics leave the unreachable samples out, and a warning names their share.
  EXPECT_EQ(r.samples.all.count, r.samples.points.size() - r.samples.unreachable);
  // Reachable samples left bare are rare: at the shadow's rim, only a gun moved to the end of
  // its interval would reach them.
  Index bare = 0;
  for (Index i = 0; i < r.samples.points.size(); ++i) bare += r.samples.reachable[i] && r.samples.rel_error[i] < -0.99;
  EXPECT_LT(bare, r.samples.all.count / 20) << bare << " reachable samples without coating";
  // Away from the lip the cover is as good as on a plain plate; under the lip's rim it cannot be
  // (the samples there are reachable only through the gap).
  std::vector<std::uint8_t> open(static_cast<size_t>(r.samples.points.size()));
  for (Index i = 0; i < r.samples.points.size(); ++i) {
    const double x = r.samples.points.position(i, 0);
    open[i] = r.samples.interior[i] && r.samples.reachable[i] && (x < -40 || x > 100);
  }
  const ErrorStats away = error_stats(r.samples.rel_error, open);
  EXPECT_GT(away.count, 50);
  EXPECT_LT(away.mean_abs_rel_error, 0.02);
  bool warned = false;
  for (const std::string& w : r.warnings) warned = warned || w.find("unreachable") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_LT(r.recompute.max_abs_diff_over_target, 1e-3);
}

TEST(PlanAdmissible, TiltedGunsReachUnderTheLip) {
  const Mesh m = plate_with_lip();
  PlanOptions straight = lip_options();
  straight.max_tilt_deg = 0;
  const PlanResult a = plan(m, straight);
  const PlanResult b = plan(m, lip_options());
  ASSERT_GT(b.admissibility.back().reaimed, 0);
  EXPECT_LT(b.admissibility.back().dropped, a.admissibility.back().dropped);
  EXPECT_LT(b.samples.unreachable, a.samples.unreachable / 4);
  EXPECT_LT(b.samples.inner.mean_abs_rel_error, 0.6 * a.samples.inner.mean_abs_rel_error);
  // A re-aimed gun stands tilted, still clear of the part along its new axis.
  const SurfaceQuery q(b.mesh);
  const Points g = b.guns.positions();
  for (Index j = 0; j < b.guns.size(); ++j) {
    const Eigen::Vector3d base = b.guns.base.row(j), n = b.guns.direction.row(j);
    EXPECT_FALSE(q.first_hit(base, n, 0.01, b.guns.distance_mm[j]) < b.guns.distance_mm[j]) << j;
    EXPECT_GE(q.distance(g.row(j).transpose(), 100), b.options.clearance_mm - 0.06) << j;
  }
  EXPECT_LT(b.recompute.max_abs_diff_over_target, 1e-3);
}

}  // namespace
}  // namespace sprayplan
