#include "sprayplan/subdivision.h"

#include <array>
#include <cmath>
#include <sstream>
#include <string>
#include <unordered_map>

#include "sprayplan/error.h"

namespace sprayplan {

bool SubdivisionOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(max_edge_mm > 0 && std::isfinite(max_edge_mm)))
    why << "max_edge_mm must be > 0, got " << max_edge_mm;
  else if (max_faces < 1)
    why << "max_faces must be >= 1, got " << max_faces;
  if (error) *error = why.str();
  return why.str().empty();
}

namespace {

std::uint64_t edge_key(Index a, Index b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}

}  // namespace

Subdivision subdivide_long_edges(const Mesh& in, const SubdivisionOptions& o) {
  std::string why;
  if (!o.validate(&why)) throw usage_error("invalid subdivision options: " + why);
  Subdivision s;
  s.mesh = in;
  s.face_parent.resize(static_cast<size_t>(in.num_faces()));
  for (Index f = 0; f < in.num_faces(); ++f) s.face_parent[static_cast<size_t>(f)] = f;
  const double limit2 = o.max_edge_mm * o.max_edge_mm;
  // 40 passes halve an edge 2^40 times: beyond any mesh; the bound only guards against NaNs.
  for (int pass = 0; pass < 40; ++pass) {
    Mesh& m = s.mesh;
    std::unordered_map<std::uint64_t, Index> mid;
    Index added_faces = 0;
    for (Index f = 0; f < m.num_faces(); ++f) {
      int split = 0;
      for (int k = 0; k < 3; ++k) {
        const Index a = m.faces(f, k), b = m.faces(f, (k + 1) % 3);
        if ((m.vertices.row(a) - m.vertices.row(b)).squaredNorm() > limit2) {
          mid.emplace(edge_key(a, b), -1);
          ++split;
        }
      }
      added_faces += split;
    }
    if (mid.empty()) break;
    if (static_cast<std::int64_t>(m.num_faces()) + added_faces > o.max_faces) {
      s.complete = false;
      break;
    }
    // New vertices in face order, so the result does not depend on the hash table's order.
    const Index v0 = m.num_vertices();
    std::vector<std::array<Index, 2>> ends;
    for (Index f = 0; f < m.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const Index a = m.faces(f, k), b = m.faces(f, (k + 1) % 3);
        auto it = mid.find(edge_key(a, b));
        if (it != mid.end() && it->second < 0) {
          it->second = v0 + static_cast<Index>(ends.size());
          ends.push_back({a, b});
        }
      }
    const Index nv = v0 + static_cast<Index>(ends.size());
    m.vertices.conservativeResize(nv, 3);
    const bool target = m.vertex_target_mm.size() == v0, mask = m.vertex_mask.size() == v0;
    if (target) m.vertex_target_mm.conservativeResize(nv);
    if (mask) m.vertex_mask.conservativeResize(nv);
    for (size_t e = 0; e < ends.size(); ++e) {
      const Index v = v0 + static_cast<Index>(e), a = ends[e][0], b = ends[e][1];
      m.vertices.row(v) = 0.5 * (m.vertices.row(a) + m.vertices.row(b));
      if (target) m.vertex_target_mm[v] = 0.5 * (m.vertex_target_mm[a] + m.vertex_target_mm[b]);
      if (mask) m.vertex_mask[v] = 0.5 * (m.vertex_mask[a] + m.vertex_mask[b]);
    }
    Triangles faces(m.num_faces() + added_faces, 3);
    std::vector<Index> parent;
    parent.reserve(static_cast<size_t>(faces.rows()));
    Index n = 0;
    auto emit = [&](Index a, Index b, Index c, Index p) {
      faces.row(n++) << a, b, c;
      parent.push_back(p);
    };
    auto length2 = [&](Index a, Index b) { return (m.vertices.row(a) - m.vertices.row(b)).squaredNorm(); };
    for (Index f = 0; f < m.num_faces(); ++f) {
      const Index p = s.face_parent[static_cast<size_t>(f)];
      std::array<Index, 3> c{m.faces(f, 0), m.faces(f, 1), m.faces(f, 2)}, e{-1, -1, -1};
      int split = 0;
      for (int k = 0; k < 3; ++k) {
        auto it = mid.find(edge_key(c[k], c[(k + 1) % 3]));
        if (it != mid.end()) e[k] = it->second, ++split;
      }
      if (split == 0) {
        emit(c[0], c[1], c[2], p);
      } else if (split == 3) {
        emit(c[0], e[0], e[2], p);
        emit(e[0], c[1], e[1], p);
        emit(e[2], e[1], c[2], p);
        emit(e[0], e[1], e[2], p);
      } else if (split == 1) {
        int k = 0;
        while (e[k] < 0) ++k;
        const Index a = c[k], b = c[(k + 1) % 3], cc = c[(k + 2) % 3], mm = e[k];
        emit(a, mm, cc, p);
        emit(mm, b, cc, p);
      } else {
        // Rotate so that edges (a,b) and (b,c) are split and (c,a) is not.
        int k = 0;
        while (e[(k + 2) % 3] >= 0) ++k;
        const Index a = c[k], b = c[(k + 1) % 3], cc = c[(k + 2) % 3];
        const Index mab = e[k], mbc = e[(k + 1) % 3];
        emit(mab, b, mbc, p);
        // The quad a, mab, mbc, c: cut along its shorter diagonal.
        if (length2(a, mbc) <= length2(mab, cc)) {
          emit(a, mab, mbc, p);
          emit(a, mbc, cc, p);
        } else {
          emit(a, mab, cc, p);
          emit(mab, mbc, cc, p);
        }
      }
    }
    m.faces = std::move(faces);
    s.face_parent = std::move(parent);
    s.passes = pass + 1;
  }
  return s;
}

}  // namespace sprayplan
