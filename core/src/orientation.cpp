#include "sprayplan/orientation.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "sprayplan/surface_query.h"

namespace sprayplan {

std::vector<Index> face_components(const Mesh& mesh, const MeshTopology& topo, Index* count) {
  const Index nf = mesh.num_faces();
  std::vector<Index> comp(static_cast<size_t>(nf), -1);
  Index c = 0;
  std::vector<Index> queue;
  for (Index seed = 0; seed < nf; ++seed) {
    if (comp[seed] >= 0) continue;
    comp[seed] = c;
    queue.assign(1, seed);
    for (size_t q = 0; q < queue.size(); ++q) {
      const Index f = queue[q];
      for (int k = 0; k < 3; ++k) {
        const Index g = topo.face_neighbors(f, k);
        if (g >= 0 && comp[g] < 0) comp[g] = c, queue.push_back(g);
      }
    }
    ++c;
  }
  if (count) *count = c;
  return comp;
}

OrientationReport orient_outward(Mesh& mesh) {
  OrientationReport rep;
  const Index nf = mesh.num_faces();
  if (nf == 0) return rep;
  const MeshTopology topo = build_topology(mesh);
  const std::vector<Index> comp = face_components(mesh, topo, &rep.components);

  // 1. Consistent winding inside each component: flip[g] relative to the component's seed.
  std::vector<std::int8_t> flip(static_cast<size_t>(nf), -1);
  std::vector<Index> queue;
  auto directed = [&](Index f, int k) { return std::make_pair(mesh.faces(f, k), mesh.faces(f, (k + 1) % 3)); };
  for (Index seed = 0; seed < nf; ++seed) {
    if (flip[seed] >= 0) continue;
    flip[seed] = 0;
    queue.assign(1, seed);
    for (size_t q = 0; q < queue.size(); ++q) {
      const Index f = queue[q];
      for (int k = 0; k < 3; ++k) {
        const Index g = topo.face_neighbors(f, k);
        if (g < 0) continue;
        const auto [a, b] = directed(f, k);
        // Consistent neighbours traverse the shared edge in opposite directions.
        bool same = false;
        for (int kk = 0; kk < 3; ++kk)
          if (directed(g, kk) == std::make_pair(a, b)) same = true;
        const std::int8_t want = static_cast<std::int8_t>(flip[f] ^ (same ? 1 : 0));
        if (flip[g] < 0) {
          flip[g] = want;
          queue.push_back(g);
        } else if (flip[g] != want && f < g) {
          ++rep.non_orientable_edges;
        }
      }
    }
  }

  // 2. Closed components: none of their faces touches a boundary edge.
  std::vector<std::uint8_t> closed(static_cast<size_t>(rep.components), 1);
  for (Index f : topo.boundary_edge_faces) closed[comp[f]] = 0;
  rep.closed_components = static_cast<Index>(std::count(closed.begin(), closed.end(), 1));

  const Points fn = face_normals(mesh);
  const Eigen::VectorXd area = face_areas(mesh);
  // A component's sign s (1: reverse all its faces after step 1).
  std::vector<std::int8_t> sign(static_cast<size_t>(rep.components), 0);
  // Open sheets: keep the side most of the area faces already.
  std::vector<double> kept(static_cast<size_t>(rep.components), 0), total(static_cast<size_t>(rep.components), 0);
  for (Index f = 0; f < nf; ++f) {
    total[comp[f]] += area[f];
    if (flip[f] == 0) kept[comp[f]] += area[f];
  }
  for (Index c = 0; c < rep.components; ++c)
    if (!closed[c]) sign[c] = kept[c] * 2 >= total[c] ? 0 : 1;

  if (rep.closed_components > 0) {
    // Inside/outside against the closed components only: an open sheet has no inside.
    Mesh shells;
    std::vector<Index> shell_faces;
    for (Index f = 0; f < nf; ++f)
      if (closed[comp[f]]) shell_faces.push_back(f);
    shells.vertices = mesh.vertices;
    shells.faces.resize(static_cast<Index>(shell_faces.size()), 3);
    for (size_t k = 0; k < shell_faces.size(); ++k)
      shells.faces.row(static_cast<Index>(k)) = mesh.faces.row(shell_faces[k]);
    const SurfaceQuery query(shells);
    const double diag = bounding_box(mesh).diagonal().norm();
    // Probe faces: the largest of each component, so that a ray starts well inside a face.
    std::vector<std::vector<Index>> by_comp(static_cast<size_t>(rep.components));
    for (Index f : shell_faces) by_comp[comp[f]].push_back(f);
    constexpr int kProbes = 7;
#pragma omp parallel for schedule(dynamic, 1)
    for (Index c = 0; c < rep.components; ++c) {
      if (!closed[c]) continue;
      std::vector<Index>& faces = by_comp[c];
      const size_t probes = std::min<size_t>(kProbes, faces.size());
      std::partial_sort(faces.begin(), faces.begin() + static_cast<std::ptrdiff_t>(probes), faces.end(),
                        [&](Index a, Index b) { return area[a] != area[b] ? area[a] > area[b] : a < b; });
      int outward = 0, inward = 0;
      for (size_t p = 0; p < probes; ++p) {
        const Index f = faces[p];
        const Eigen::Vector3d centroid = (mesh.corner(f, 0) + mesh.corner(f, 1) + mesh.corner(f, 2)) / 3;
        Eigen::Vector3d n = fn.row(f).transpose();
        if (flip[f]) n = -n;
        if (!(n.squaredNorm() > 0)) continue;
        // Off the exact normal a little, so the ray does not run along an edge of an axis-aligned
        // CAD part.
        Eigen::Vector3d t = n.unitOrthogonal();
        const Eigen::Vector3d dir = (n + 0.0137 * t + 0.0071 * n.cross(t)).normalized();
        // Skip the probe's own face by t_near, not by moving the origin: Embree rounds the origin
        // to float, which could put it behind the face.
        const int hits = query.crossings(centroid, dir, 1e-5 * diag + 1e-6);
        (hits % 2 == 0 ? outward : inward) += 1;
      }
      sign[c] = inward > outward ? 1 : 0;
    }
    for (Index c = 0; c < rep.components; ++c) rep.turned_components += closed[c] && sign[c];
  }

  for (Index f = 0; f < nf; ++f) {
    if ((flip[f] ^ sign[comp[f]]) == 0) continue;
    std::swap(mesh.faces(f, 1), mesh.faces(f, 2));
    ++rep.flipped_faces;
    if (!rep.flipped_face_runs.empty() && rep.flipped_face_runs.back().second == f)
      rep.flipped_face_runs.back().second = f + 1;
    else
      rep.flipped_face_runs.emplace_back(f, f + 1);
  }
  return rep;
}

}  // namespace sprayplan
