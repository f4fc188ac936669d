#pragma once
// The workpiece: a triangle mesh in mm. The coated side is the side the face normals point to
// (counter-clockwise winding seen from that side), SPEC §1.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <vector>

namespace sprayplan {

using Index = std::int32_t;
/// #n × 3 points or vectors, one row each (structure of arrays in Eigen's row-major layout, so
/// that a row's three coordinates are contiguous, as Embree and OpenGL want them).
using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #F × 3 vertex indices, counter-clockwise seen from the coated side.
using Triangles = Eigen::Matrix<Index, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct Mesh {
  Points vertices;                   // #V × 3, mm
  Triangles faces;                   // #F × 3
  Eigen::VectorXd vertex_target_mm;  // #V target thickness (PLY property `target_mm`), or empty
  Eigen::VectorXd vertex_mask;       // #V, 1 on surface that must stay bare (PLY `mask`), or empty

  Index num_vertices() const { return static_cast<Index>(vertices.rows()); }
  Index num_faces() const { return static_cast<Index>(faces.rows()); }
  bool has_target() const { return vertex_target_mm.size() == vertices.rows() && vertices.rows() > 0; }
  bool has_mask() const { return vertex_mask.size() == vertices.rows() && vertices.rows() > 0; }
  Eigen::Vector3d corner(Index f, int k) const { return vertices.row(faces(f, k)).transpose(); }
};

/// #F × 3 unit face normals (zero rows for degenerate faces).
Points face_normals(const Mesh& mesh);
/// #F face areas in mm².
Eigen::VectorXd face_areas(const Mesh& mesh);
double surface_area(const Mesh& mesh);
Eigen::AlignedBox3d bounding_box(const Mesh& mesh);
/// #V × 3 unit vertex normals, incident face normals weighted by their corner angles.
Points vertex_normals(const Mesh& mesh);
/// Reverses every face's winding: the other side becomes the coated side (`--flip`).
void flip_orientation(Mesh& mesh);
/// Multiplies every coordinate by `factor` (`--unit-scale`).
void scale(Mesh& mesh, double factor);

/// Edge adjacency of a mesh. Edge k of face f runs from corner k to corner (k + 1) % 3.
struct MeshTopology {
  /// #F × 3: the face across edge k of face f, or -1 where the edge is a boundary edge or a
  /// non-manifold edge (more than two faces), which surface walks treat as a wall.
  Triangles face_neighbors;
  /// Boundary edges (exactly one incident face), oriented as in that face.
  std::vector<std::array<Index, 2>> boundary_edges;
  /// The face of each boundary edge.
  std::vector<Index> boundary_edge_faces;
  /// Closed vertex loops formed by the boundary edges, in the boundary edges' orientation.
  std::vector<std::vector<Index>> boundary_loops;
  Index non_manifold_edges = 0;
  /// Interior edges whose two faces traverse them in the same direction (inconsistent winding).
  Index inconsistently_oriented_edges = 0;
  /// Vertex adjacency in CSR form: the neighbours of vertex v are
  /// vertex_neighbors[vertex_offsets[v] .. vertex_offsets[v + 1]), sorted ascending.
  std::vector<Index> vertex_offsets;
  std::vector<Index> vertex_neighbors;
  /// Faces incident to each vertex, CSR form like the above.
  std::vector<Index> vertex_face_offsets;
  std::vector<Index> vertex_faces;

  bool closed() const { return boundary_edges.empty() && non_manifold_edges == 0; }
};

MeshTopology build_topology(const Mesh& mesh);

}  // namespace sprayplan
