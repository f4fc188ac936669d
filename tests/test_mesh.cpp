#include <gtest/gtest.h>

#include "sprayplan/mesh.h"

namespace sprayplan {
namespace {

// Two triangles forming the unit square in z = 0, normals +z.
Mesh unit_square() {
  Mesh m;
  m.vertices.resize(4, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 0, 2, 3;
  return m;
}

TEST(Mesh, NormalsAndAreas) {
  const Mesh m = unit_square();
  const Points n = face_normals(m);
  EXPECT_DOUBLE_EQ(n(0, 2), 1.0);
  EXPECT_DOUBLE_EQ(n(1, 2), 1.0);
  EXPECT_DOUBLE_EQ(surface_area(m), 1.0);
  const Points vn = vertex_normals(m);
  for (Index v = 0; v < 4; ++v) EXPECT_NEAR(vn(v, 2), 1.0, 1e-15);
}

TEST(Mesh, FlipReversesNormals) {
  Mesh m = unit_square();
  flip_orientation(m);
  EXPECT_DOUBLE_EQ(face_normals(m)(0, 2), -1.0);
}

TEST(Mesh, TopologyOfSquare) {
  const Mesh m = unit_square();
  const MeshTopology t = build_topology(m);
  EXPECT_EQ(t.boundary_edges.size(), 4u);
  ASSERT_EQ(t.boundary_loops.size(), 1u);
  EXPECT_EQ(t.boundary_loops[0].size(), 4u);
  EXPECT_EQ(t.non_manifold_edges, 0);
  EXPECT_EQ(t.inconsistently_oriented_edges, 0);
  // The diagonal 0-2 is edge 2 of face 0 (2 -> 0) and edge 0 of face 1 (0 -> 2).
  EXPECT_EQ(t.face_neighbors(0, 2), 1);
  EXPECT_EQ(t.face_neighbors(1, 0), 0);
  EXPECT_EQ(t.face_neighbors(0, 0), -1);
  // Vertex 0 touches 1, 2 and 3.
  ASSERT_EQ(t.vertex_offsets[1] - t.vertex_offsets[0], 3);
  EXPECT_EQ(t.vertex_neighbors[0], 1);
  EXPECT_EQ(t.vertex_neighbors[2], 3);
}

TEST(Mesh, TopologyCountsNonManifoldAndInconsistentEdges) {
  Mesh m = unit_square();
  // A third face on the diagonal makes it non-manifold.
  m.vertices.conservativeResize(5, 3);
  m.vertices.row(4) << 0.5, 0.5, 1;
  m.faces.conservativeResize(3, 3);
  m.faces.row(2) << 0, 2, 4;
  EXPECT_EQ(build_topology(m).non_manifold_edges, 1);

  Mesh bad = unit_square();
  bad.faces.row(1) << 0, 3, 2;  // winding against face 0 across the diagonal
  EXPECT_EQ(build_topology(bad).inconsistently_oriented_edges, 1);
}

TEST(Mesh, ClosedTetrahedron) {
  Mesh m;
  m.vertices.resize(4, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.faces.resize(4, 3);
  m.faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  const MeshTopology t = build_topology(m);
  EXPECT_TRUE(t.closed());
  EXPECT_EQ(t.inconsistently_oriented_edges, 0);
  for (Index f = 0; f < 4; ++f)
    for (int k = 0; k < 3; ++k) EXPECT_GE(t.face_neighbors(f, k), 0);
}

}  // namespace
}  // namespace sprayplan
