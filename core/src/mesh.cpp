#include "sprayplan/mesh.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace sprayplan {

Points face_normals(const Mesh& mesh) {
  Points n(mesh.num_faces(), 3);
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d c = (mesh.corner(f, 1) - mesh.corner(f, 0)).cross(mesh.corner(f, 2) - mesh.corner(f, 0));
    const double len = c.norm();
    if (len > 0) {
      n.row(f) = (c / len).transpose();
    } else {
      n.row(f).setZero();
    }
  }
  return n;
}

Eigen::VectorXd face_areas(const Mesh& mesh) {
  Eigen::VectorXd a(mesh.num_faces());
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    a[f] = 0.5 * (mesh.corner(f, 1) - mesh.corner(f, 0)).cross(mesh.corner(f, 2) - mesh.corner(f, 0)).norm();
  }
  return a;
}

double surface_area(const Mesh& mesh) { return face_areas(mesh).sum(); }

Eigen::AlignedBox3d bounding_box(const Mesh& mesh) {
  Eigen::AlignedBox3d box;
  for (Index v = 0; v < mesh.num_vertices(); ++v) box.extend(mesh.vertices.row(v).transpose());
  return box;
}

Points vertex_normals(const Mesh& mesh) {
  Points n = Points::Zero(mesh.num_vertices(), 3);
  const Points fn = face_normals(mesh);
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d e1 = mesh.corner(f, (k + 1) % 3) - mesh.corner(f, k);
      const Eigen::Vector3d e2 = mesh.corner(f, (k + 2) % 3) - mesh.corner(f, k);
      const double denom = e1.norm() * e2.norm();
      if (denom <= 0) continue;
      const double angle = std::acos(std::clamp(e1.dot(e2) / denom, -1.0, 1.0));
      n.row(mesh.faces(f, k)) += angle * fn.row(f);
    }
  }
  for (Index v = 0; v < n.rows(); ++v) {
    const double len = n.row(v).norm();
    if (len > 0) n.row(v) /= len;
  }
  return n;
}

void flip_orientation(Mesh& mesh) {
  for (Index f = 0; f < mesh.num_faces(); ++f) std::swap(mesh.faces(f, 1), mesh.faces(f, 2));
}

void scale(Mesh& mesh, double factor) { mesh.vertices *= factor; }

namespace {

std::uint64_t edge_key(Index a, Index b) {
  const auto lo = static_cast<std::uint64_t>(std::min(a, b));
  const auto hi = static_cast<std::uint64_t>(std::max(a, b));
  return (hi << 32) | lo;
}

void build_csr(Index n, const std::vector<std::pair<Index, Index>>& pairs, std::vector<Index>& offsets,
               std::vector<Index>& values) {
  offsets.assign(static_cast<size_t>(n) + 1, 0);
  for (const auto& [a, b] : pairs) ++offsets[static_cast<size_t>(a) + 1];
  std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
  values.resize(pairs.size());
  std::vector<Index> fill(offsets.begin(), offsets.end() - 1);
  for (const auto& [a, b] : pairs) values[static_cast<size_t>(fill[a]++)] = b;
  for (Index v = 0; v < n; ++v) {
    auto begin = values.begin() + offsets[v], end = values.begin() + offsets[v + 1];
    std::sort(begin, end);  // the pairs passed in are unique, so no duplicates remain
  }
}

}  // namespace

MeshTopology build_topology(const Mesh& mesh) {
  MeshTopology topo;
  const Index nf = mesh.num_faces();
  const Index nv = mesh.num_vertices();
  topo.face_neighbors = Triangles::Constant(nf, 3, -1);

  // Half-edges sorted by undirected key: each run of equal keys is one edge.
  struct HalfEdge {
    std::uint64_t key;
    Index face;
    int k;
  };
  std::vector<HalfEdge> half(static_cast<size_t>(nf) * 3);
  for (Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      half[static_cast<size_t>(f) * 3 + k] = {edge_key(mesh.faces(f, k), mesh.faces(f, (k + 1) % 3)), f, k};
    }
  }
  std::sort(half.begin(), half.end(), [](const HalfEdge& a, const HalfEdge& b) {
    return a.key != b.key ? a.key < b.key : (a.face != b.face ? a.face < b.face : a.k < b.k);
  });

  std::vector<std::pair<Index, Index>> vv;
  vv.reserve(half.size() * 2);
  for (size_t i = 0; i < half.size();) {
    size_t j = i;
    while (j < half.size() && half[j].key == half[i].key) ++j;
    const HalfEdge& h0 = half[i];
    const Index a = mesh.faces(h0.face, h0.k), b = mesh.faces(h0.face, (h0.k + 1) % 3);
    vv.emplace_back(a, b);
    vv.emplace_back(b, a);
    const size_t count = j - i;
    if (count == 1) {
      topo.boundary_edges.push_back({a, b});
      topo.boundary_edge_faces.push_back(h0.face);
    } else if (count == 2) {
      const HalfEdge& h1 = half[i + 1];
      topo.face_neighbors(h0.face, h0.k) = h1.face;
      topo.face_neighbors(h1.face, h1.k) = h0.face;
      if (mesh.faces(h1.face, h1.k) == a) ++topo.inconsistently_oriented_edges;
    } else {
      ++topo.non_manifold_edges;
    }
    i = j;
  }
  build_csr(nv, vv, topo.vertex_offsets, topo.vertex_neighbors);

  std::vector<std::pair<Index, Index>> vf;
  vf.reserve(static_cast<size_t>(nf) * 3);
  for (Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) vf.emplace_back(mesh.faces(f, k), f);
  build_csr(nv, vf, topo.vertex_face_offsets, topo.vertex_faces);

  // Chain boundary edges into loops. Where several boundary edges leave one vertex (two loops
  // touching there), the lowest-numbered unused edge is taken: deterministic, and every edge is
  // used exactly once.
  std::unordered_multimap<Index, size_t> outgoing;
  for (size_t e = 0; e < topo.boundary_edges.size(); ++e) outgoing.emplace(topo.boundary_edges[e][0], e);
  std::vector<char> used(topo.boundary_edges.size(), 0);
  for (size_t start = 0; start < topo.boundary_edges.size(); ++start) {
    if (used[start]) continue;
    std::vector<Index> loop;
    size_t e = start;
    while (!used[e]) {
      used[e] = 1;
      loop.push_back(topo.boundary_edges[e][0]);
      const Index next_vertex = topo.boundary_edges[e][1];
      size_t best = topo.boundary_edges.size();
      auto range = outgoing.equal_range(next_vertex);
      for (auto it = range.first; it != range.second; ++it)
        if (!used[it->second] && it->second < best) best = it->second;
      if (best == topo.boundary_edges.size()) break;
      e = best;
    }
    topo.boundary_loops.push_back(std::move(loop));
  }
  return topo;
}

}  // namespace sprayplan
