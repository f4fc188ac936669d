#include "triangle_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sprayplan/orientation.h"
#include "sprayplan/surface_query.h"

namespace sprayplan {

TriangleGrid::TriangleGrid(const Mesh& mesh, double cell_mm) : mesh_(mesh) {
  const Index nf = mesh.num_faces();
  centre_.resize(static_cast<size_t>(nf));
  radius_.resize(static_cast<size_t>(nf));

  Eigen::AlignedBox3d box;
  double edge_sum = 0;
  for (Index f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = mesh.corner(f, 0), b = mesh.corner(f, 1), c = mesh.corner(f, 2);
    const Eigen::Vector3d m = (a + b + c) / 3;
    centre_[f] = m;
    radius_[f] = std::sqrt(std::max({(a - m).squaredNorm(), (b - m).squaredNorm(), (c - m).squaredNorm()}));
    max_radius_ = std::max(max_radius_, radius_[f]);
    edge_sum += (b - a).norm() + (c - b).norm() + (a - c).norm();
    box.extend(m);
  }
  if (nf == 0) box.extend(Eigen::Vector3d::Zero());
  const Eigen::Vector3d size = box.sizes();
  double h = cell_mm > 0 ? cell_mm : 2 * edge_sum / std::max<double>(1, 3.0 * nf);
  // Keep the dense grid to about 2 million cells whatever the part's extent.
  constexpr double kMaxCells = 2e6;
  auto cells = [&](double s) {
    return (std::floor(size.x() / s) + 1) * (std::floor(size.y() / s) + 1) * (std::floor(size.z() / s) + 1);
  };
  if (!(h > 0)) h = 1;
  while (cells(h) > kMaxCells) h *= 1.25;
  cell_ = h;
  origin_ = box.min();
  for (int k = 0; k < 3; ++k) dims_[k] = static_cast<int>(std::floor(size[k] / h)) + 1;
  begin_.assign(static_cast<size_t>(dims_[0]) * dims_[1] * dims_[2] + 1, 0);
  std::vector<std::int64_t> cell_of(static_cast<size_t>(nf));
  for (Index f = 0; f < nf; ++f) {
    cell_of[f] = linear(clamp_cell(centre_[f]));
    ++begin_[cell_of[f] + 1];
  }
  for (size_t i = 1; i < begin_.size(); ++i) begin_[i] += begin_[i - 1];
  faces_.resize(static_cast<size_t>(nf));
  std::vector<std::int32_t> fill(begin_.begin(), begin_.end() - 1);
  for (Index f = 0; f < nf; ++f) faces_[fill[cell_of[f]]++] = f;
  half_diagonal_ = 0.5 * std::sqrt(3.0) * h;

  normal_.resize(static_cast<size_t>(nf));
  unit_normal_.resize(static_cast<size_t>(nf));
  min_altitude_.resize(static_cast<size_t>(nf));
  for (Index f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = mesh.corner(f, 0), b = mesh.corner(f, 1), c = mesh.corner(f, 2);
    normal_[f] = (b - a).cross(c - a);
    const double area2 = normal_[f].norm();
    unit_normal_[f] = area2 > 0 ? Eigen::Vector3d(normal_[f] / area2) : Eigen::Vector3d::Zero();
    min_altitude_[f] = area2 / std::max({(b - a).norm(), (c - b).norm(), (a - c).norm(), 1e-300});
  }
  // A component is one-sided when every edge has exactly one neighbour, which runs it the other
  // way round.
  const MeshTopology topo = build_topology(mesh);
  neighbours_ = topo.face_neighbors;
  Index components = 0;
  const std::vector<Index> component = face_components(mesh, topo, &components);
  std::vector<std::uint8_t> closed(static_cast<size_t>(components), 1);
  for (Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const Index g = topo.face_neighbors(f, k), a = mesh.faces(f, k), b = mesh.faces(f, (k + 1) % 3);
      bool reversed = false;
      for (int j = 0; g >= 0 && j < 3; ++j) reversed |= mesh.faces(g, j) == b && mesh.faces(g, (j + 1) % 3) == a;
      if (!reversed) closed[component[f]] = 0;
    }
  one_sided_.resize(static_cast<size_t>(nf));
  for (Index f = 0; f < nf; ++f) one_sided_[f] = closed[component[f]];
}

Index TriangleGrid::nearest_face(const Eigen::Vector3d& p, double max_mm) const {
  const double reach = max_mm + max_radius_;
  Index best = -1;
  double best_d2 = max_mm * max_mm;
  any_face_in(p.array() - reach, p.array() + reach, [&](Index f) {
    const double r = radius_[f] + max_mm;
    if ((centre_[f] - p).squaredNorm() > r * r) return false;
    const double d2 =
        (closest_point_on_triangle(p, mesh_.corner(f, 0), mesh_.corner(f, 1), mesh_.corner(f, 2)) - p).squaredNorm();
    if (d2 <= best_d2) best = f, best_d2 = d2;
    return false;
  });
  return best;
}

void TriangleGrid::cull(const Frustum& fr, std::vector<Index>& out) const {
  Eigen::AlignedBox3d box(fr.apex);
  for (const Eigen::Vector3d& c : fr.far_corners) box.extend(c);
  std::array<int, 3> c0, c1;
  if (!cell_range(box.min().array() - max_radius_, box.max().array() + max_radius_, c0, c1)) return;
  const double reach = half_diagonal_ + max_radius_;
  // The half-spaces n·(p − apex) ≥ bound, with `reach` of slack for a cell's contents.
  std::array<Eigen::Vector3d, 6> n;
  std::array<double, 6> bound;
  for (int k = 0; k < 4; ++k) n[k] = fr.side[k], bound[k] = -reach;
  n[4] = fr.axis, bound[4] = -reach;               // in front of the apex
  n[5] = -fr.axis, bound[5] = -fr.far_mm - reach;  // before the far plane
  for (int z = c0[2]; z <= c1[2]; ++z)
    for (int y = c0[1]; y <= c1[1]; ++y) {
      const double cy = origin_[1] + cell_ * (y + 0.5) - fr.apex[1], cz = origin_[2] + cell_ * (z + 0.5) - fr.apex[2];
      // x (relative to the apex) of the row's cell centres that satisfy every half-space.
      double lo = -std::numeric_limits<double>::infinity(), hi = -lo;
      for (int k = 0; k < 6 && lo <= hi; ++k) {
        const double rest = bound[k] - n[k][1] * cy - n[k][2] * cz;  // need n_x·x ≥ rest
        if (n[k][0] > 1e-12)
          lo = std::max(lo, rest / n[k][0]);
        else if (n[k][0] < -1e-12)
          hi = std::min(hi, rest / n[k][0]);
        else if (rest > 0)
          hi = -std::numeric_limits<double>::infinity();
      }
      if (!(lo <= hi)) continue;
      const double x_lo = (lo + fr.apex[0] - origin_[0]) / cell_ - 0.5,
                   x_hi = (hi + fr.apex[0] - origin_[0]) / cell_ - 0.5;
      const int xa = std::max(c0[0], static_cast<int>(std::ceil(std::max(x_lo, -1.0))));
      const int xb = std::min(c1[0], static_cast<int>(std::floor(std::min(x_hi, 1e9))));
      for (int x = xa; x <= xb; ++x) {
        const std::int64_t cell = linear({x, y, z});
        for (std::int32_t k = begin_[cell]; k < begin_[cell + 1]; ++k)
          if (fr.meets(centre_[faces_[k]], radius_[faces_[k]])) out.push_back(faces_[k]);
      }
    }
}

bool TriangleGrid::occluded(const Eigen::Vector3d& o, const Eigen::Vector3d& s, double tol_mm) const {
  const double len = (s - o).norm();
  if (!(len > tol_mm)) return false;
  const Eigen::Vector3d d = (s - o) / len;
  const Eigen::Vector3d lo = o.cwiseMin(s).array() - max_radius_, hi = o.cwiseMax(s).array() + max_radius_;
  return any_face_in(lo, hi, [&](Index f) { return blocks(f, o, d, len - tol_mm); });
}

bool TriangleGrid::occluded(const Eigen::Vector3d& o, const Eigen::Vector3d& s, double tol_mm, const Index* faces,
                            std::size_t count) const {
  const double len = (s - o).norm();
  if (!(len > tol_mm)) return false;
  const Eigen::Vector3d d = (s - o) / len;
  for (std::size_t k = 0; k < count; ++k)
    if (blocks(faces[k], o, d, len - tol_mm)) return true;
  return false;
}

}  // namespace sprayplan
