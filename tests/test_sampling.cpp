#include <gtest/gtest.h>

#include <cmath>

#include "sprayplan/sampling.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

double coefficient_of_variation(const Eigen::VectorXd& x) {
  const double mean = x.mean();
  return std::sqrt((x.array() - mean).square().mean()) / mean;
}

TEST(Turk, EvenOnPlane) {
  const Mesh plane = test::grid_plane(200, 200, 2.5);
  const MeshTopology topo = build_topology(plane);
  TurkOptions opt;
  TurkSummary sum;
  const SurfacePoints pts = distribute_points(plane, topo, opt, &sum);
  EXPECT_EQ(pts.size(), std::llround(40000.0 / (4.2 * 4.2)));
  const Eigen::VectorXd nn = nearest_neighbour_distances(pts.position, 3 * opt.spacing_mm);
  const double cv = coefficient_of_variation(nn);
  std::printf("plane: %d points, nn mean %.3f mm, cv %.4f, %llu tests\n", pts.size(), nn.mean(), cv,
              static_cast<unsigned long long>(sum.neighbour_tests));
  EXPECT_LT(cv, 0.06);
  // Every point stays on the plane and inside it.
  EXPECT_LT(pts.position.col(2).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LE(pts.position.col(0).cwiseAbs().maxCoeff(), 100.0);
  EXPECT_LE(pts.position.col(1).cwiseAbs().maxCoeff(), 100.0);
}

TEST(Turk, EvenOnCurvedPatch) {
  const Mesh cyl = test::cylinder_arc(100, 200, 120, 2.5);
  const MeshTopology topo = build_topology(cyl);
  TurkOptions opt;
  const SurfacePoints pts = distribute_points(cyl, topo, opt);
  const Eigen::VectorXd nn = nearest_neighbour_distances(pts.position, 3 * opt.spacing_mm);
  const double cv = coefficient_of_variation(nn);
  std::printf("cylinder: %d points, nn mean %.3f mm, cv %.4f\n", pts.size(), nn.mean(), cv);
  EXPECT_LT(cv, 0.06);
  // Points lie on the cylinder (within the chord error of 2.5 mm facets).
  for (Index i = 0; i < pts.size(); ++i) {
    const double r = std::hypot(pts.position(i, 0), pts.position(i, 2));
    EXPECT_NEAR(r, 100.0, 0.01);
  }
}

TEST(Turk, DeterministicForSeed) {
  const Mesh plane = test::grid_plane(60, 60, 2.5);
  const MeshTopology topo = build_topology(plane);
  TurkOptions opt;
  opt.seed = 7;
  const SurfacePoints a = distribute_points(plane, topo, opt);
  const SurfacePoints b = distribute_points(plane, topo, opt);
  EXPECT_EQ(a.position, b.position);
  opt.seed = 8;
  const SurfacePoints c = distribute_points(plane, topo, opt);
  EXPECT_NE(a.position, c.position);
}

TEST(Turk, NeighbourTestsGrowLinearly) {
  // Counted, not timed: the spatial hash keeps the work per point constant.
  TurkOptions opt;
  opt.iterations = 10;
  std::vector<double> per_point;
  for (double side : {100.0, 200.0, 400.0}) {
    const Mesh plane = test::grid_plane(side, side, 5.0);
    TurkSummary sum;
    distribute_points(plane, build_topology(plane), opt, &sum);
    per_point.push_back(static_cast<double>(sum.neighbour_tests) / sum.points);
  }
  // 16x the points, yet the tests per point stay level (they fall slightly, as the boundary's
  // share shrinks); all-pairs testing would multiply them by 16.
  EXPECT_LT(per_point[2], 1.02 * per_point[0]);
  EXPECT_GT(per_point[2], 0.75 * per_point[0]);
  EXPECT_LT(per_point[2], 1.02 * per_point[1]);
}

TEST(Turk, OptionsValidate) {
  std::string why;
  EXPECT_TRUE(TurkOptions{}.validate(&why));
  TurkOptions bad;
  bad.spacing_mm = -1;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("spacing_mm"), std::string::npos);
}

}  // namespace
}  // namespace sprayplan
