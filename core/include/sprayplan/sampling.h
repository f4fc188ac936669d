#pragma once
// Turk's point distribution (paper §4.1, SPEC §1): area-weighted random points on the mesh,
// then repulsion between neighbours (found by spatial hashing) until the spacing is even.
// Points move along the surface by walking across edges, so they never leave the mesh; a
// boundary repels like a mirror, which keeps points about half a spacing inside it (each point
// stands for the same area, also along the boundary).

#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

/// Points on a mesh, structure of arrays. Row i of each matrix belongs to point i.
struct SurfacePoints {
  Points position;          // #n × 3, mm
  Points normal;            // #n × 3, the unit normal of the face holding the point (m_i)
  std::vector<Index> face;  // #n, the face holding the point
  Points barycentric;       // #n × 3, weights of the face's corners

  Index size() const { return static_cast<Index>(position.rows()); }
};

struct TurkOptions {
  double spacing_mm = 4.2;  // one point per spacing² of area (SPEC §3)
  std::uint64_t seed = 1;
  int iterations = 40;  // repulsion rounds
  /// Repulsion radius as a multiple of the hexagonal neighbour distance h = spacing·√(2/√3).
  double repulsion_radius = 2.0;
  /// Ignore neighbours whose face normal points the other way (the far side of a thin wall).
  bool ignore_opposite_faces = true;

  bool validate(std::string* error) const;
};

struct TurkSummary {
  Index points = 0;
  int iterations = 0;
  std::uint64_t neighbour_tests = 0;  // distance tests made through the spatial hash
  double seconds = 0;
};

/// Distributes round(area / spacing²) points over the faces of `mesh` (all of them).
/// `topology` must be build_topology(mesh). Deterministic for a seed and thread count
/// (in fact independent of the thread count: moves are computed from the previous round).
SurfacePoints distribute_points(const Mesh& mesh, const MeshTopology& topology, const TurkOptions& options,
                                TurkSummary* summary = nullptr);

/// Nearest-neighbour distance of each point (through a spatial hash with the given cell size;
/// a point with no neighbour within the cell size gets +inf).
Eigen::VectorXd nearest_neighbour_distances(const Points& points, double cell_mm);

/// Interpolates a per-vertex field at the points (barycentric).
Eigen::VectorXd interpolate_vertex_field(const Mesh& mesh, const SurfacePoints& points, const Eigen::VectorXd& field);

}  // namespace sprayplan
