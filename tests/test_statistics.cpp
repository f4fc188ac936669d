#include <gtest/gtest.h>

#include "sprayplan/random.h"
#include "sprayplan/statistics.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

TEST(Statistics, MeanMaxAndNearestRankPercentile) {
  Eigen::VectorXd target = Eigen::VectorXd::Constant(20, 2.0);
  Eigen::VectorXd thick(20);
  for (int i = 0; i < 20; ++i) thick[i] = 2.0 * (1 + (i % 2 ? 1 : -1) * 0.01 * (i + 1));
  const Eigen::VectorXd e = relative_errors(thick, target);
  EXPECT_NEAR(e[0], -0.01, 1e-15);
  const ErrorStats st = error_stats(e);
  EXPECT_EQ(st.count, 20);
  EXPECT_NEAR(st.mean_abs_rel_error, 0.105, 1e-12);  // (1 + ... + 20)/20 %
  EXPECT_NEAR(st.max_abs_rel_error, 0.20, 1e-12);
  EXPECT_NEAR(st.p95_abs_rel_error, 0.19, 1e-12);  // rank ceil(0.95·20) = 19
  std::vector<std::uint8_t> mask(20, 0);
  mask[3] = mask[4] = 1;
  const ErrorStats sub = error_stats(e, mask);
  EXPECT_EQ(sub.count, 2);
  EXPECT_NEAR(sub.mean_abs_rel_error, 0.045, 1e-12);
  EXPECT_EQ(error_stats(e, std::vector<std::uint8_t>(20, 0)).count, 0);
}

TEST(Statistics, BoundaryDistanceOnPlaneAndClosedMesh) {
  const Mesh plane = test::grid_plane(200, 100, 5);
  const MeshTopology topo = build_topology(plane);
  Random rng(5);
  Points pts(500, 3);
  for (int i = 0; i < 500; ++i) pts.row(i) << 200 * (rng.uniform() - 0.5), 100 * (rng.uniform() - 0.5), 0;
  const Eigen::VectorXd d = boundary_distance(plane, topo, pts);
  const Eigen::VectorXd capped = boundary_distance(plane, topo, pts, 16);
  for (int i = 0; i < 500; ++i) {
    const double expected = std::min(100 - std::abs(pts(i, 0)), 50 - std::abs(pts(i, 1)));
    EXPECT_NEAR(d[i], expected, 1e-9);
    if (expected <= 16)
      EXPECT_NEAR(capped[i], expected, 1e-9);
    else
      EXPECT_TRUE(std::isinf(capped[i]));
  }
  const std::vector<std::uint8_t> interior = interior_mask(d, 16);
  for (int i = 0; i < 500; ++i) EXPECT_EQ(interior[i], d[i] > 16 ? 1 : 0);

  Mesh tet;
  tet.vertices.resize(4, 3);
  tet.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  tet.faces.resize(4, 3);
  tet.faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  EXPECT_TRUE(std::isinf(boundary_distance(tet, build_topology(tet), pts.topRows(3))[0]));
}

}  // namespace
}  // namespace sprayplan
