#include "sprayplan/masks.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <unordered_map>

#include "sprayplan/guns.h"
#include "sprayplan/surface_query.h"

namespace sprayplan {

bool MaskOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(tolerance_um > 0) || !std::isfinite(tolerance_um) || tolerance_um > 1e5)
    why << "tolerance_um must be a positive number of µm (up to 1e5), got " << tolerance_um;
  else if (!(mesh_distance_mm > 0) || !std::isfinite(mesh_distance_mm))
    why << "mesh_distance_mm must be a positive number of mm, got " << mesh_distance_mm;
  else if (!(rim_spacing >= 0 && rim_spacing <= 1))
    why << "rim_spacing must lie in [0, 1] (a fraction of the sample spacing; 0: no rim row), got " << rim_spacing;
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

SurfacePoints mask_rim_points(const Mesh& mesh, double spacing_mm) {
  SurfacePoints out;
  if (!mesh.has_mask() || !(spacing_mm > 0)) return out;
  // The isoline a hair above 0.5: linear along the segment, so every point on it interpolates
  // to 0.5 + 1e-6 and masked_points counts it masked despite rounding.
  constexpr double kLevel = 0.5 + 1e-6;
  std::vector<Eigen::Vector3d> pos, nrm, bary;
  std::vector<Index> face;
  // Thinning: a grid of cells half a spacing wide, the points accepted so far by cell.
  const double keep_apart = 0.5 * spacing_mm;
  std::unordered_map<std::uint64_t, std::vector<Index>> cells;
  auto cell_key = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    constexpr std::int64_t kOffset = 1 << 20;
    return (static_cast<std::uint64_t>(x + kOffset) & 0x1FFFFF) |
           ((static_cast<std::uint64_t>(y + kOffset) & 0x1FFFFF) << 21) |
           ((static_cast<std::uint64_t>(z + kOffset) & 0x1FFFFF) << 42);
  };
  auto try_add = [&](Index f, const Eigen::Vector3d& w, const Eigen::Vector3d& n) {
    const Eigen::Vector3d p = w[0] * mesh.corner(f, 0) + w[1] * mesh.corner(f, 1) + w[2] * mesh.corner(f, 2);
    const std::int64_t cx = static_cast<std::int64_t>(std::floor(p.x() / keep_apart)),
                       cy = static_cast<std::int64_t>(std::floor(p.y() / keep_apart)),
                       cz = static_cast<std::int64_t>(std::floor(p.z() / keep_apart));
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          const auto it = cells.find(cell_key(cx + dx, cy + dy, cz + dz));
          if (it == cells.end()) continue;
          for (Index k : it->second)
            if ((pos[static_cast<size_t>(k)] - p).squaredNorm() < keep_apart * keep_apart) return;
        }
    cells[cell_key(cx, cy, cz)].push_back(static_cast<Index>(pos.size()));
    pos.push_back(p), nrm.push_back(n), bary.push_back(w), face.push_back(f);
  };
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    double m[3];
    int masked = 0;
    for (int k = 0; k < 3; ++k) m[k] = mesh.vertex_mask[mesh.faces(f, k)], masked += m[k] >= 0.5;
    if (masked == 0 || masked == 3) continue;
    // The corner on its own side and the two edges from it that the isoline crosses.
    int o = 0;
    for (int k = 0; k < 3; ++k)
      if ((m[k] >= 0.5) == (masked == 1)) o = k;
    Eigen::Vector3d ends[2];
    for (int e = 0; e < 2; ++e) {
      const int q = (o + 1 + e) % 3;
      // From the masked corner a of the edge towards the coated one b: where the mask reaches kLevel
      // (clamped: a corner at exactly 0.5 is itself on the rim).
      const int a = m[o] >= 0.5 ? o : q, b = a == o ? q : o;
      const double t = std::clamp((m[a] - kLevel) / (m[a] - m[b]), 0.0, 1.0);
      ends[e] = Eigen::Vector3d::Zero();
      ends[e][a] = 1 - t, ends[e][b] = t;
    }
    const Eigen::Vector3d p0 =
        ends[0][0] * mesh.corner(f, 0) + ends[0][1] * mesh.corner(f, 1) + ends[0][2] * mesh.corner(f, 2);
    const Eigen::Vector3d p1 =
        ends[1][0] * mesh.corner(f, 0) + ends[1][1] * mesh.corner(f, 1) + ends[1][2] * mesh.corner(f, 2);
    const Eigen::Vector3d n = (mesh.corner(f, 1) - mesh.corner(f, 0)).cross(mesh.corner(f, 2) - mesh.corner(f, 0));
    if (!(n.norm() > 0)) continue;  // a degenerate face has no normal to aim by
    // The midpoints of n equal pieces: no point is shared with the neighbouring face's segment,
    // and the gap across the shared edge is at most one piece.
    const int pieces = std::max(1, static_cast<int>(std::ceil((p1 - p0).norm() / spacing_mm)));
    for (int k = 0; k < pieces; ++k) {
      const double s = (k + 0.5) / pieces;
      try_add(f, (1 - s) * ends[0] + s * ends[1], n.normalized());
    }
  }
  const Index count = static_cast<Index>(pos.size());
  out.position.resize(count, 3), out.normal.resize(count, 3), out.barycentric.resize(count, 3);
  out.face = std::move(face);
  for (Index i = 0; i < count; ++i) {
    out.position.row(i) = pos[static_cast<size_t>(i)].transpose();
    out.normal.row(i) = nrm[static_cast<size_t>(i)].transpose();
    out.barycentric.row(i) = bary[static_cast<size_t>(i)].transpose();
  }
  return out;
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
        value = (mesh.vertex_mask[mesh.faces(f, 0)] + mesh.vertex_mask[mesh.faces(f, 1)] +
                 mesh.vertex_mask[mesh.faces(f, 2)]) /
                3;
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
