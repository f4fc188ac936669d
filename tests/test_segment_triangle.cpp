// The one exact segment–triangle test (segment_triangle.h) that the oracle, the Embree backend's
// hit confirmation and the EGL backend's decisions share.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sprayplan/segment_triangle.h"

namespace sprayplan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const Eigen::Vector3d a(0, 0, 0), b(10, 0, 0), c(0, 10, 0);  // in z = 0

TEST(SegmentTriangle, DistanceToAnInteriorHit) {
  const Eigen::Vector3d o(2, 3, 7), d(0, 0, -1);
  EXPECT_DOUBLE_EQ(ray_triangle_distance(o, d, a, b, c), 7);
  // Slanted: from (2, 3, 7) towards (4, 4, 0), 7.348... away.
  const Eigen::Vector3d to(4, 4, 0);
  EXPECT_NEAR(ray_triangle_distance(o, (to - o).normalized(), a, b, c), (to - o).norm(), 1e-12);
  // Either winding: the test is two-sided, as occlusion is.
  EXPECT_DOUBLE_EQ(ray_triangle_distance(o, d, a, c, b), 7);
}

TEST(SegmentTriangle, MissesOutsideBehindAndParallel) {
  EXPECT_EQ(ray_triangle_distance({8, 8, 5}, {0, 0, -1}, a, b, c), kInf);   // beyond the hypotenuse
  EXPECT_EQ(ray_triangle_distance({-1, 2, 5}, {0, 0, -1}, a, b, c), kInf);  // beside the edge x = 0
  EXPECT_EQ(ray_triangle_distance({2, 3, -5}, {0, 0, -1}, a, b, c), kInf);  // the plane lies behind
  EXPECT_EQ(ray_triangle_distance({2, 3, 0}, {1, 0, 0}, a, b, c), kInf);    // in the plane
  EXPECT_EQ(ray_triangle_distance({2, 3, 1}, {1, 0, 0}, a, b, c), kInf);    // parallel above it
}

TEST(SegmentTriangle, AHitOnASharedEdgeCountsForBothFaces) {
  // Two triangles sharing the edge from b to c: a ray through its midpoint hits both, so no ray
  // slips between the faces of a mesh.
  const Eigen::Vector3d e(10, 10, 0), o(5, 5, 3), d(0, 0, -1);
  EXPECT_DOUBLE_EQ(ray_triangle_distance(o, d, a, b, c), 3);
  EXPECT_DOUBLE_EQ(ray_triangle_distance(o, d, b, e, c), 3);
  // And through the shared vertex b.
  EXPECT_DOUBLE_EQ(ray_triangle_distance({10, 0, 2}, d, a, b, c), 2);
  EXPECT_DOUBLE_EQ(ray_triangle_distance({10, 0, 2}, d, b, e, c), 2);
}

TEST(SegmentTriangle, GrazingRaysAreDecidedInDoublePrecision) {
  // A ray descending at 0.01° from 1 m away lands 2 mm inside the edge x = 0 — where float rays
  // grazing a surface made Embree report hits that were not there. In double it lands where it
  // should, to a nanometre.
  const double slope = 1.7453292519943295e-4;  // tan 0.01°
  const Eigen::Vector3d o(-1000, 5, 1002 * slope), d = Eigen::Vector3d(1, 0, -slope).normalized();
  const double t = ray_triangle_distance(o, d, a, b, c);
  ASSERT_LT(t, kInf);
  const Eigen::Vector3d hit = o + t * d;
  EXPECT_NEAR(hit.x(), 2, 1e-6);
  EXPECT_NEAR(hit.y(), 5, 1e-12);
  EXPECT_NEAR(hit.z(), 0, 1e-9);
  // Landing 2 mm outside instead, it misses.
  const Eigen::Vector3d o2(-1000, 5, 998 * slope);
  EXPECT_EQ(ray_triangle_distance(o2, d, a, b, c), kInf);
}

}  // namespace
}  // namespace sprayplan
