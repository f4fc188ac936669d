// Splitting long edges for the coating map: every edge ends short enough, the surface and its
// area stay the same, each face knows its workpiece face, the mesh stays conforming (no
// T-junctions), the input's vertices keep their indices and the fields are interpolated.
#include <gtest/gtest.h>

#include "sprayplan/error.h"
#include "sprayplan/subdivision.h"

namespace sprayplan {
namespace {

/// A 30 × 10 mm rectangle of two triangles with a target linear in x, and a long thin triangle
/// beside it sharing no edge.
Mesh rectangle_and_sliver() {
  Mesh m;
  m.vertices.resize(7, 3);
  m.vertices << 0, 0, 0, 30, 0, 0, 30, 10, 0, 0, 10, 0, 40, 0, 0, 70, 0, 0, 40, 1, 0;
  m.faces.resize(3, 3);
  m.faces << 0, 1, 2, 0, 2, 3, 4, 5, 6;
  m.vertex_target_mm.resize(7);
  for (Index v = 0; v < 7; ++v) m.vertex_target_mm[v] = 1 + 0.01 * m.vertices(v, 0);
  return m;
}

double max_edge(const Mesh& m) {
  double e = 0;
  for (Index f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) e = std::max(e, (m.corner(f, k) - m.corner(f, (k + 1) % 3)).norm());
  return e;
}

TEST(Subdivision, SplitsEveryLongEdgeAndKeepsTheSurface) {
  const Mesh in = rectangle_and_sliver();
  SubdivisionOptions o;
  o.max_edge_mm = 2.5;
  const Subdivision s = subdivide_long_edges(in, o);
  EXPECT_TRUE(s.complete);
  EXPECT_LE(max_edge(s.mesh), 2.5 + 1e-12);
  EXPECT_GT(s.passes, 3);
  // The input's vertices first, unchanged.
  EXPECT_EQ(s.mesh.vertices.topRows(7), in.vertices);
  // Areas per workpiece face are preserved, and every new face has the normal of its parent.
  const Eigen::VectorXd a_in = face_areas(in), a = face_areas(s.mesh);
  const Points n_in = face_normals(in), n = face_normals(s.mesh);
  Eigen::VectorXd per_parent = Eigen::VectorXd::Zero(3);
  ASSERT_EQ(s.face_parent.size(), static_cast<size_t>(s.mesh.num_faces()));
  for (Index f = 0; f < s.mesh.num_faces(); ++f) {
    const Index p = s.face_parent[static_cast<size_t>(f)];
    per_parent[p] += a[f];
    EXPECT_GT(n.row(f).dot(n_in.row(p)), 1 - 1e-12) << "face " << f << " turned against its parent";
  }
  for (Index p = 0; p < 3; ++p) EXPECT_NEAR(per_parent[p], a_in[p], 1e-9 * a_in[p]);
  // Conforming: the boundary is exactly the input's outline (a T-junction would leave edges
  // with one face inside the rectangle), 30 + 10 + 30 + 10 + 30 + 1 + sqrt(900 + 1) mm.
  const MeshTopology t = build_topology(s.mesh);
  EXPECT_EQ(t.non_manifold_edges, 0);
  double boundary = 0;
  for (const auto& e : t.boundary_edges) boundary += (s.mesh.vertices.row(e[0]) - s.mesh.vertices.row(e[1])).norm();
  EXPECT_NEAR(boundary, 111 + std::sqrt(901.0), 1e-9);
  EXPECT_EQ(t.inconsistently_oriented_edges, 0);
  // Linear fields stay linear: the target at every new vertex is 1 + 0.01·x.
  ASSERT_EQ(s.mesh.vertex_target_mm.size(), s.mesh.num_vertices());
  for (Index v = 7; v < s.mesh.num_vertices(); ++v)
    EXPECT_NEAR(s.mesh.vertex_target_mm[v], 1 + 0.01 * s.mesh.vertices(v, 0), 1e-12);
}

TEST(Subdivision, ShortEdgesAreLeftAlone) {
  const Mesh in = rectangle_and_sliver();
  SubdivisionOptions o;
  o.max_edge_mm = 100;
  const Subdivision s = subdivide_long_edges(in, o);
  EXPECT_EQ(s.passes, 0);
  EXPECT_EQ(s.mesh.faces, in.faces);
  EXPECT_EQ(s.mesh.vertices, in.vertices);
}

TEST(Subdivision, TheFaceBudgetStopsIt) {
  const Mesh in = rectangle_and_sliver();
  SubdivisionOptions o;
  o.max_edge_mm = 0.1;
  o.max_faces = 500;
  const Subdivision s = subdivide_long_edges(in, o);
  EXPECT_FALSE(s.complete);
  EXPECT_LE(s.mesh.num_faces(), 500);
  EXPECT_GT(s.mesh.num_faces(), 100);  // it went as far as the budget allowed
}

TEST(Subdivision, OptionsNameTheWrongField) {
  SubdivisionOptions o;
  std::string why;
  EXPECT_TRUE(o.validate(&why));
  o.max_edge_mm = 0;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("max_edge_mm"), std::string::npos);
  EXPECT_THROW(subdivide_long_edges(rectangle_and_sliver(), o), Error);
}

}  // namespace
}  // namespace sprayplan
