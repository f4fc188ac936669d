#include "sprayplan/masks.h"

#include <cmath>
#include <sstream>

#include "sprayplan/guns.h"
#include "sprayplan/surface_query.h"

namespace sprayplan {

bool MaskOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(tolerance_um > 0) || !std::isfinite(tolerance_um) || tolerance_um > 1e5)
    why << "tolerance_um must be a positive number of µm (up to 1e5), got " << tolerance_um;
  else if (!(mesh_distance_mm > 0) || !std::isfinite(mesh_distance_mm))
    why << "mesh_distance_mm must be a positive number of mm, got " << mesh_distance_mm;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

void mask_from_mesh(Mesh& mesh, const Mesh& mask, double distance_mm) {
  const SurfaceQuery query(mask);
  mesh.vertex_mask.resize(mesh.num_vertices());
#pragma omp parallel for schedule(static)
  for (Index v = 0; v < mesh.num_vertices(); ++v)
    mesh.vertex_mask[v] = query.distance(mesh.vertices.row(v).transpose(), 2 * distance_mm) <= distance_mm ? 1.0 : 0.0;
}

std::vector<std::uint8_t> masked_points(const Mesh& mesh, const SurfacePoints& points) {
  std::vector<std::uint8_t> out(static_cast<size_t>(points.size()), 0);
  if (!mesh.has_mask()) return out;
  const Eigen::VectorXd m = interpolate_vertex_field(mesh, points, mesh.vertex_mask);
  for (Index i = 0; i < points.size(); ++i) out[static_cast<size_t>(i)] = m[i] >= 0.5;
  return out;
}

std::vector<std::array<Index, 2>> mask_rim_edges(const Mesh& mesh, const MeshTopology& t) {
  std::vector<std::array<Index, 2>> rim;
  if (!mesh.has_mask()) return rim;
  for (Index v = 0; v < mesh.num_vertices(); ++v)
    for (Index k = t.vertex_offsets[v]; k < t.vertex_offsets[v + 1]; ++k) {
      const Index u = t.vertex_neighbors[k];
      if (u > v && (mesh.vertex_mask[v] >= 0.5) != (mesh.vertex_mask[u] >= 0.5)) rim.push_back({v, u});
    }
  return rim;
}

std::vector<Index> guns_off_mask(const Mesh& mesh, const GunLevel& level) {
  std::vector<Index> keep;
  for (Index j = 0; j < level.size(); ++j) {
    bool masked = false;
    if (mesh.has_mask()) {
      const Index f = level.workpiece_face[static_cast<size_t>(j)];
      const Eigen::Vector3d a = mesh.corner(f, 0), b = mesh.corner(f, 1), c = mesh.corner(f, 2);
      double value;
      if (level.on_strip[static_cast<size_t>(j)]) {
        value = (mesh.vertex_mask[mesh.faces(f, 0)] + mesh.vertex_mask[mesh.faces(f, 1)] + mesh.vertex_mask[mesh.faces(f, 2)]) / 3;
      } else {
        // Barycentric weights of the base in its face (it lies on it).
        const Eigen::Vector3d p = level.base.row(j).transpose();
        const Eigen::Vector3d n = (b - a).cross(c - a);
        const double area2 = n.squaredNorm();
        const double wa = area2 > 0 ? (b - p).cross(c - p).dot(n) / area2 : 1.0 / 3;
        const double wb = area2 > 0 ? (c - p).cross(a - p).dot(n) / area2 : 1.0 / 3;
        value = wa * mesh.vertex_mask[mesh.faces(f, 0)] + wb * mesh.vertex_mask[mesh.faces(f, 1)] +
                (1 - wa - wb) * mesh.vertex_mask[mesh.faces(f, 2)];
      }
      masked = value >= 0.5;
    }
    if (!masked) keep.push_back(j);
  }
  return keep;
}

}  // namespace sprayplan
