#include "sprayplan/creases.h"

#include <cmath>
#include <numbers>
#include <numeric>

namespace sprayplan {

namespace {

bool is_crease(const Points& fn, Index f, Index g, double cos_limit) {
  const double c = fn.row(f).dot(fn.row(g));
  // A degenerate face (zero normal) never makes a crease.
  return fn.row(f).squaredNorm() > 0 && fn.row(g).squaredNorm() > 0 && c < cos_limit;
}

/// The surface turns away from its normals across edge k of f (an outside edge of a solid):
/// g's far corner lies behind f's plane.
bool convex_edge(const Mesh& mesh, const Points& fn, Index f, int k, Index g) {
  const Index a = mesh.faces(f, k), b = mesh.faces(f, (k + 1) % 3);
  for (int kk = 0; kk < 3; ++kk) {
    const Index c = mesh.faces(g, kk);
    if (c != a && c != b) return (mesh.vertices.row(c) - mesh.vertices.row(a)).dot(fn.row(f)) < 0;
  }
  return false;
}

double cos_of(double angle_deg) { return angle_deg >= 180 ? -2.0 : std::cos(angle_deg * std::numbers::pi / 180); }

}  // namespace

std::vector<std::array<Index, 2>> crease_edges(const Mesh& mesh, const MeshTopology& topo, double angle_deg) {
  std::vector<std::array<Index, 2>> out;
  if (angle_deg >= 180) return out;
  const Points fn = face_normals(mesh);
  const double limit = cos_of(angle_deg);
  for (Index f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Index g = topo.face_neighbors(f, k);
      if (g > f && is_crease(fn, f, g, limit)) out.push_back({mesh.faces(f, k), mesh.faces(f, (k + 1) % 3)});
    }
  return out;
}

std::vector<Index> corner_groups(const Mesh& mesh, const MeshTopology& topo, double angle_deg, Index* count) {
  const Index nf = mesh.num_faces();
  std::vector<Index> parent(static_cast<size_t>(nf) * 3);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](Index x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto join = [&](Index a, Index b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  auto corner_of = [&](Index f, Index v) {
    for (int k = 0; k < 3; ++k)
      if (mesh.faces(f, k) == v) return 3 * f + k;
    return Index{-1};
  };
  const Points fn = face_normals(mesh);
  const double limit = cos_of(angle_deg);
  for (Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const Index g = topo.face_neighbors(f, k);
      if (g <= f || (is_crease(fn, f, g, limit) && convex_edge(mesh, fn, f, k, g))) continue;
      // The two faces share this edge's end points: their corners there smooth together.
      for (const Index v : {mesh.faces(f, k), mesh.faces(f, (k + 1) % 3)}) {
        const Index a = corner_of(f, v), b = corner_of(g, v);
        if (a >= 0 && b >= 0) join(a, b);
      }
    }
  std::vector<Index> id(parent.size(), -1), out(parent.size());
  Index n = 0;
  for (size_t c = 0; c < parent.size(); ++c) {
    const Index r = find(static_cast<Index>(c));
    if (id[r] < 0) id[r] = n++;
    out[c] = id[r];
  }
  if (count) *count = n;
  return out;
}

}  // namespace sprayplan
