#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sprayplan/guns.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

constexpr double kR = 48.75 * 0.33128;  // footprint radius at the paper's defaults, ~16.15 mm

TEST(GunSurface, StripAroundPlaneHasOffsetArea) {
  const Mesh plane = test::grid_plane(200, 200, 2.5);
  const MeshTopology topo = build_topology(plane);
  const GunSurface s = build_gun_surface(plane, topo, kR);
  // Full-width quads along the edges; the corners are turned over a few edges, covering less
  // than the round offset's π R² but more than the bare kite.
  EXPECT_GT(s.strip_area_mm2(), 800 * kR + 2 * kR * kR);
  EXPECT_LT(s.strip_area_mm2(), 800 * kR + std::numbers::pi * kR * kR);
  EXPECT_EQ(s.topology.inconsistently_oriented_edges, 0);
  EXPECT_EQ(s.topology.non_manifold_edges, 0);
  EXPECT_EQ(s.topology.boundary_loops.size(), 1u);
  // The strip continues the plane and faces the same way.
  const Points fn = face_normals(s.mesh);
  for (Index f = 0; f < s.mesh.num_faces(); ++f) EXPECT_NEAR(fn(f, 2), 1.0, 1e-12);
  EXPECT_NEAR(s.mesh.vertices.col(0).maxCoeff(), 100 + kR, 1e-9);
  EXPECT_LT(s.mesh.vertices.col(2).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(GunSurface, NoStripWhenWidthIsZero) {
  const Mesh plane = test::grid_plane(50, 50, 2.5);
  const GunSurface s = build_gun_surface(plane, build_topology(plane), 0);
  EXPECT_EQ(s.mesh.num_faces(), plane.num_faces());
  EXPECT_DOUBLE_EQ(s.strip_area_mm2(), 0);
}

TEST(GunSurface, ConcaveCornerDoesNotFold) {
  // An L-shaped plate with edges as long as the strip is wide: the offset of its concave inner
  // corner would fold; the strip must stay one sheet, every face facing +z.
  Mesh l = test::grid_plane(100, 100, 10);
  std::vector<Index> keep;
  for (Index f = 0; f < l.num_faces(); ++f) {
    const Eigen::Vector3d c = (l.corner(f, 0) + l.corner(f, 1) + l.corner(f, 2)) / 3;
    if (!(c.x() > 0 && c.y() > 0)) keep.push_back(f);
  }
  Triangles faces(static_cast<Index>(keep.size()), 3);
  for (size_t k = 0; k < keep.size(); ++k) faces.row(static_cast<Index>(k)) = l.faces.row(keep[k]);
  l.faces = faces;
  const GunSurface s = build_gun_surface(l, build_topology(l), 10);
  const Points fn = face_normals(s.mesh);
  for (Index f = 0; f < s.mesh.num_faces(); ++f) EXPECT_GT(fn(f, 2), 0.99) << f;
  EXPECT_EQ(s.topology.inconsistently_oriented_edges, 0);
  // 400 mm of outline at 10 mm, give or take the five convex corners (up to π/4 R² each) and
  // the concave one (down to −R²).
  EXPECT_GT(s.strip_area_mm2(), 4000 - 100);
  EXPECT_LT(s.strip_area_mm2(), 4000 + 5 * std::numbers::pi / 4 * 100);
}

TEST(GunDirections, SmoothedOnCylinderAreRadial) {
  const Mesh cyl = test::cylinder_arc(100, 200, 120, 2.5);
  const MeshTopology topo = build_topology(cyl);
  const Points d = smoothed_vertex_directions(cyl, topo, 5);
  // Inside, the averaging keeps the radial direction; within a few rings of the curved ends it
  // leans, as averaging over one-sided neighbourhoods must.
  double worst_inside = 1, worst = 1;
  for (Index v = 0; v < cyl.num_vertices(); ++v) {
    const Eigen::Vector3d radial(cyl.vertices(v, 0), 0, cyl.vertices(v, 2));
    const double c = d.row(v).dot(radial.normalized());
    worst = std::min(worst, c);
    if (std::abs(std::atan2(cyl.vertices(v, 0), cyl.vertices(v, 2))) < 50 * std::numbers::pi / 180 &&
        std::abs(cyl.vertices(v, 1)) < 90)
      worst_inside = std::min(worst_inside, c);
  }
  EXPECT_GT(worst_inside, std::cos(0.01 * std::numbers::pi / 180));
  EXPECT_GT(worst, std::cos(3.0 * std::numbers::pi / 180));
  EXPECT_LT(worst, std::cos(0.5 * std::numbers::pi / 180));
}

TEST(GunDirections, SmoothingBlendsASharpEdge) {
  // A roof of two planes meeting at 90° along x = 0: unsmoothed, the ridge vertices point up
  // the bisector and their neighbours straight along their face normals; five rounds spread
  // the turn over five vertex rings on each side.
  Mesh roof = test::grid_plane(40, 40, 2);
  for (Index v = 0; v < roof.num_vertices(); ++v) roof.vertices(v, 2) = -std::abs(roof.vertices(v, 0));
  const MeshTopology topo = build_topology(roof);
  const Points d0 = smoothed_vertex_directions(roof, topo, 0);
  const Points d5 = smoothed_vertex_directions(roof, topo, 5);
  // A vertex one ring from the ridge (x = 2): raw it is the face normal (45° from z); smoothed it
  // turns toward the bisector.
  for (Index v = 0; v < roof.num_vertices(); ++v) {
    if (std::abs(roof.vertices(v, 0) - 2) > 1e-9 || std::abs(roof.vertices(v, 1)) > 10) continue;
    EXPECT_NEAR(d0(v, 2), std::sqrt(0.5), 1e-9);
    EXPECT_GT(d5(v, 2), d0(v, 2) + 0.05);
  }
}

TEST(GunLevels, DensityHalvesPerLevelAndStripGunsExist) {
  const Mesh plane = test::grid_plane(200, 200, 2.5);
  const MeshTopology topo = build_topology(plane);
  const GunSurface s = build_gun_surface(plane, topo, kR);
  GunLayoutOptions opt;
  opt.levels = 3;
  const std::vector<GunLevel> levels = make_gun_levels(s, opt);
  ASSERT_EQ(levels.size(), 3u);
  const double area = 40000 + s.strip_area_mm2();
  for (int l = 0; l < 3; ++l) {
    const GunLevel& g = levels[static_cast<size_t>(l)];
    EXPECT_NEAR(g.spacing_mm, 4.7 * std::pow(2.0, (2 - l) / 2.0), 1e-12);
    EXPECT_EQ(g.size(), std::llround(area / (g.spacing_mm * g.spacing_mm)));
    Index strip = 0;
    for (Index j = 0; j < g.size(); ++j) {
      strip += g.on_strip[j];
      EXPECT_NEAR(g.direction(j, 2), 1.0, 1e-12);
      const bool outside = std::abs(g.base(j, 0)) > 100 || std::abs(g.base(j, 1)) > 100;
      EXPECT_EQ(outside, g.on_strip[j] == 1) << j;
      // A strip gun belongs to a boundary face of the plane: one with a corner on the boundary.
      const Index f = g.workpiece_face[j];
      ASSERT_GE(f, 0);
      ASSERT_LT(f, plane.num_faces());
      if (g.on_strip[j]) {
        double edge = 0;
        for (int k = 0; k < 3; ++k)
          edge = std::max(edge, plane.vertices.row(plane.faces(f, k)).head<2>().cwiseAbs().maxCoeff());
        EXPECT_NEAR(edge, 100.0, 1e-9);
      }
    }
    EXPECT_NEAR(static_cast<double>(strip) / g.size(), s.strip_area_mm2() / area, 0.03);
  }
  // Independently generated: the coarse level is no subset of the fine one.
  EXPECT_NE(levels[1].base.row(0), levels[2].base.row(0));
}

TEST(GunLevels, OptionsValidate) {
  std::string why;
  EXPECT_TRUE(GunLayoutOptions{}.validate(&why));
  GunLayoutOptions bad;
  bad.levels = 0;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("levels"), std::string::npos);
}

}  // namespace
}  // namespace sprayplan
