#include "sprayplan/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sprayplan/spatial_hash.h"

namespace sprayplan {

Eigen::VectorXd relative_errors(const Eigen::VectorXd& a, const Eigen::VectorXd& s) {
  return (s.array() > 0).select((a - s).array() / s.array(), 0.0).matrix();
}

ErrorStats error_stats(const Eigen::VectorXd& e, const std::vector<std::uint8_t>& mask) {
  std::vector<double> v;
  v.reserve(static_cast<size_t>(e.size()));
  for (Index i = 0; i < e.size(); ++i)
    if (mask.empty() || mask[i]) v.push_back(std::abs(e[i]));
  ErrorStats st;
  st.count = static_cast<Index>(v.size());
  if (v.empty()) return st;
  double sum = 0;
  for (double x : v) sum += x;
  st.mean_abs_rel_error = sum / static_cast<double>(v.size());
  st.max_abs_rel_error = *std::max_element(v.begin(), v.end());
  // Nearest rank: the smallest value with at least 95 % of the values at or below it.
  const size_t rank = static_cast<size_t>(std::ceil(0.95 * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(rank - 1), v.end());
  st.p95_abs_rel_error = v[rank - 1];
  return st;
}

Eigen::VectorXd edge_distance(const Mesh& mesh, const std::vector<std::array<Index, 2>>& edges, const Points& pts,
                              double cap) {
  const Index n = static_cast<Index>(pts.rows());
  Eigen::VectorXd out = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  if (edges.empty() || n == 0) return out;
  // Probes every `cell/2` along each edge; a point's nearest edge has a probe within
  // dist + cell/4, so growing the search ring by ring finds it.
  double longest = 0;
  for (const auto& e : edges) longest = std::max(longest, (mesh.vertices.row(e[0]) - mesh.vertices.row(e[1])).norm());
  const Eigen::AlignedBox3d box = bounding_box(mesh);
  const double cell = std::max(longest, 1e-3 * box.diagonal().norm());
  Points probes;
  std::vector<Index> probe_edge;
  {
    std::vector<Eigen::Vector3d> p;
    for (size_t k = 0; k < edges.size(); ++k) {
      const Eigen::Vector3d a = mesh.vertices.row(edges[k][0]);
      const Eigen::Vector3d b = mesh.vertices.row(edges[k][1]);
      const int pieces = std::max(1, static_cast<int>(std::ceil((b - a).norm() / (0.5 * cell))));
      for (int q = 0; q <= pieces; ++q) {
        p.push_back(a + (b - a) * (static_cast<double>(q) / pieces));
        probe_edge.push_back(static_cast<Index>(k));
      }
    }
    probes.resize(static_cast<Index>(p.size()), 3);
    for (size_t k = 0; k < p.size(); ++k) probes.row(static_cast<Index>(k)) = p[k];
  }
  auto segment_distance = [&](const Eigen::Vector3d& x, Index k) {
    const Eigen::Vector3d a = mesh.vertices.row(edges[k][0]);
    const Eigen::Vector3d ab = mesh.vertices.row(edges[k][1]).transpose() - a;
    const double t = std::clamp((x - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    return (x - (a + t * ab)).norm();
  };
  // Hashes at doubling cell sizes: a query at level L finds every probe within its cell size.
  std::vector<SpatialHash> levels;
  // The last level is the first that is large enough to settle "farther than the cap".
  const double reach = std::min(cap, 4 * box.diagonal().norm()) + 0.25 * cell;
  for (double c = cell;; c *= 2) {
    levels.emplace_back(c);
    levels.back().build(probes);
    if (c >= reach) break;
  }
#pragma omp parallel for schedule(dynamic, 256)
  for (Index i = 0; i < n; ++i) {
    const Eigen::Vector3d x = pts.row(i);
    for (const SpatialHash& h : levels) {
      double best = std::numeric_limits<double>::infinity();
      h.for_each_within(
          x, h.cell_size(), [&](Index k, double) { best = std::min(best, segment_distance(x, probe_edge[k])); },
          nullptr);
      // The nearest edge has a probe within best + cell/4 of x: found if that is inside the query.
      if (best + 0.25 * cell <= h.cell_size()) {
        if (best <= cap) out[i] = best;
        break;
      }
    }
  }
  return out;
}

Eigen::VectorXd boundary_distance(const Mesh& mesh, const MeshTopology& topo, const Points& pts, double cap) {
  return edge_distance(mesh, topo.boundary_edges, pts, cap);
}

std::vector<std::uint8_t> near_other_owner(const Points& points, const std::vector<Index>& owner, double radius) {
  const Index n = static_cast<Index>(points.rows());
  std::vector<std::uint8_t> band(static_cast<size_t>(n), 0);
  SpatialHash hash(radius);
  hash.build(points);
#pragma omp parallel for schedule(static)
  for (Index i = 0; i < n; ++i)
    hash.for_each_within(
        points.row(i).transpose(), radius, [&](Index j, double) { band[i] |= owner[j] != owner[i] ? 1 : 0; }, nullptr);
  return band;
}

std::vector<std::uint8_t> interior_mask(const Eigen::VectorXd& dist, double radius) {
  std::vector<std::uint8_t> m(static_cast<size_t>(dist.size()));
  for (Index i = 0; i < dist.size(); ++i) m[i] = dist[i] > radius ? 1 : 0;
  return m;
}

}  // namespace sprayplan
