// Sharp features: which edges are creases, and how the corner groups split the smoothing.
#include <gtest/gtest.h>

#include <numbers>

#include "sprayplan/creases.h"
#include "sprayplan/guns.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

TEST(Creases, ACubeHasTwelveCreasedEdgesSplitByTheGrid) {
  const Mesh m = test::welded(test::box({0, 0, 0}, {30, 30, 30}, 10));  // 3 cells per edge
  const MeshTopology t = build_topology(m);
  EXPECT_EQ(crease_edges(m, t, 40).size(), 12u * 3);
  EXPECT_TRUE(crease_edges(m, t, 180).empty());
  EXPECT_TRUE(crease_edges(m, t, 95).empty());  // the cube turns by 90° at its edges
  Index groups = 0;
  corner_groups(m, t, 40, &groups);
  // Convex edges split: every vertex on an edge has one group per face it touches.
  const Index corners = 8, edge_vertices = 12 * 2, face_vertices = 6 * 4;
  EXPECT_EQ(groups, corners * 3 + edge_vertices * 2 + face_vertices);
  corner_groups(m, t, 180, &groups);
  EXPECT_EQ(groups, m.num_vertices());
}

TEST(Creases, ConcaveEdgesDoNotSplitTheSmoothing) {
  // The inside of a box (normals inward): every crease is concave.
  Mesh m = test::welded(test::box({0, 0, 0}, {30, 30, 30}, 10));
  flip_orientation(m);
  const MeshTopology t = build_topology(m);
  EXPECT_EQ(crease_edges(m, t, 40).size(), 36u);
  Index groups = 0;
  corner_groups(m, t, 40, &groups);
  EXPECT_EQ(groups, m.num_vertices());
}

TEST(Creases, GunsNearAConvexEdgeAimAtTheirOwnFaceWhenAsked) {
  const Mesh m = test::welded(test::box({0, 0, 0}, {60, 60, 60}, 5));
  const MeshTopology t = build_topology(m);
  const GunSurface smooth = build_gun_surface(m, t, 0, 5, 180);
  const GunSurface split = build_gun_surface(m, t, 0, 5, 40);
  EXPECT_EQ(split.crease_edges, 12 * 12);
  // A point on the top face 2 mm from an edge.
  SurfacePoints p;
  p.position.resize(1, 3);
  p.normal.resize(1, 3);
  p.barycentric.resize(1, 3);
  p.face.assign(1, -1);
  const Points fn = face_normals(m);
  for (Index f = 0; f < m.num_faces() && p.face[0] < 0; ++f) {
    const Eigen::Vector3d c = (m.corner(f, 0) + m.corner(f, 1) + m.corner(f, 2)) / 3;
    if (fn(f, 2) > 0.99 && c.x() < 5 && c.y() > 25 && c.y() < 35) {
      p.face[0] = f;
      p.barycentric.row(0) << 1.0 / 3, 1.0 / 3, 1.0 / 3;
      p.position.row(0) = c;
      p.normal.row(0) = fn.row(f);
    }
  }
  ASSERT_GE(p.face[0], 0);
  const Eigen::Vector3d a = interpolate_directions(smooth, p).row(0), b = interpolate_directions(split, p).row(0);
  EXPECT_LT(a.z(), 0.95);       // smoothed across the edge: tilted towards the side face
  EXPECT_GT(b.z(), 1 - 1e-12);  // kept to its own face
}

TEST(Creases, EdgeGunsStandOnConvexEdgesAimedAlongTheBisector) {
  const Mesh m = test::welded(test::box({0, 0, 0}, {60, 60, 60}, 5));
  const MeshTopology t = build_topology(m);
  GunLevel level;
  level.spacing_mm = 4.7;
  // Every one of the 144 crease edges is 5 mm long: one gun each.
  EXPECT_EQ(add_crease_guns(m, t, 40, level), 144);
  ASSERT_EQ(level.size(), 144);
  ASSERT_EQ(level.on_strip.size(), 144u);
  ASSERT_EQ(level.workpiece_face.size(), 144u);
  for (Index j = 0; j < level.size(); ++j) {
    const Eigen::Vector3d b = level.base.row(j), n = level.direction.row(j);
    int on_face_planes = 0, bisector = 0;
    for (int c = 0; c < 3; ++c) {
      on_face_planes += std::abs(b[c]) < 1e-9 || std::abs(b[c] - 60) < 1e-9;
      bisector += std::abs(std::abs(n[c]) - std::sqrt(0.5)) < 1e-12;
      // Outward: the bisector points away from the cube's centre.
      if (std::abs(n[c]) > 0.5) {
        EXPECT_GT(n[c] * (b[c] - 30), 0) << j;
      }
    }
    EXPECT_EQ(on_face_planes, 2) << j << ": " << b.transpose();
    EXPECT_EQ(bisector, 2) << j << ": " << n.transpose();
  }
  // Longer edges get one gun per spacing.
  GunLevel coarse;
  coarse.spacing_mm = 2.5;
  EXPECT_EQ(add_crease_guns(m, t, 40, coarse), 288);
  // Inside a box every crease is concave: no edge guns.
  Mesh inside = m;
  flip_orientation(inside);
  GunLevel none;
  none.spacing_mm = 4.7;
  EXPECT_EQ(add_crease_guns(inside, build_topology(inside), 40, none), 0);
}

TEST(Creases, EveryConvexEdgeGetsAStripOnBothFacesInTheirOwnPlanes) {
  const Mesh m = test::welded(test::box({0, 0, 0}, {60, 60, 60}, 5));
  const MeshTopology t = build_topology(m);
  constexpr double w = 10;
  EXPECT_DOUBLE_EQ(build_gun_surface(m, t, w, 5, 40, false).strip_area_mm2(), 0);  // closed: no boundary
  const GunSurface s = build_gun_surface(m, t, w, 5, 40, true);
  EXPECT_EQ(s.workpiece_faces, m.num_faces());
  // Twelve edges, two sides each, 60 mm × w; the corners are turned within the strips, adding
  // less than a quarter disc per face corner (8 corners × 3 faces).
  EXPECT_GT(s.strip_area_mm2(), 24 * 60 * w);
  EXPECT_LT(s.strip_area_mm2(), 24 * 60 * w + 24 * std::numbers::pi / 4 * w * w);
  const Points fn = face_normals(s.mesh), source_fn = face_normals(m);
  for (Index f = s.workpiece_faces; f < s.mesh.num_faces(); ++f) {
    const Index from = s.source_face[static_cast<size_t>(f)];
    // In its face's plane, facing the same way, and outside the cube (in the air).
    EXPECT_GT(fn.row(f).dot(source_fn.row(from)), 1 - 1e-9) << f;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = s.mesh.corner(f, k);
      EXPECT_NEAR((p - m.corner(from, 0)).dot(source_fn.row(from).transpose()), 0, 1e-9);
      EXPECT_FALSE((p.array() > 1e-9).all() && (p.array() < 60 - 1e-9).all()) << p.transpose();
      // Strip guns aim straight at their own face.
      EXPECT_GT(s.corner_directions.row(3 * f + k).dot(source_fn.row(from)), 1 - 1e-12);
    }
  }
  // Inside out, every edge is concave: nothing to continue past.
  Mesh inside = m;
  flip_orientation(inside);
  EXPECT_DOUBLE_EQ(build_gun_surface(inside, build_topology(inside), w, 5, 40, true).strip_area_mm2(), 0);
}

}  // namespace
}  // namespace sprayplan
