#include "sprayplan/guns.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "sprayplan/creases.h"
#include "sprayplan/random.h"

namespace sprayplan {

double GunSurface::strip_area_mm2() const {
  const Eigen::VectorXd a = face_areas(mesh);
  return a.tail(mesh.num_faces() - workpiece_faces).sum();
}

Points smoothed_vertex_directions(const Mesh& mesh, const MeshTopology& topo, int iterations) {
  const Points fn = face_normals(mesh);
  Points n = Points::Zero(mesh.num_vertices(), 3);
  for (Index f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) n.row(mesh.faces(f, k)) += fn.row(f);
  auto normalise = [](Points& p) {
    for (Index v = 0; v < p.rows(); ++v) {
      const double len = p.row(v).norm();
      if (len > 0) p.row(v) /= len;
    }
  };
  normalise(n);
  Points next(n.rows(), 3);
  for (int it = 0; it < iterations; ++it) {
#pragma omp parallel for schedule(static)
    for (Index v = 0; v < n.rows(); ++v) {
      Eigen::RowVector3d s = Eigen::RowVector3d::Zero();
      for (Index k = topo.vertex_offsets[v]; k < topo.vertex_offsets[v + 1]; ++k) s += n.row(topo.vertex_neighbors[k]);
      // An isolated vertex keeps its vector.
      next.row(v) = topo.vertex_offsets[v + 1] > topo.vertex_offsets[v] ? s : n.row(v);
    }
    normalise(next);
    std::swap(n, next);
  }
  return n;
}

namespace {

Mesh cut_along(const Mesh& mesh, const std::vector<Index>& group, Index groups);

GunSurface build_on(const Mesh& mesh, const MeshTopology& topo, double width, int smoothing, double crease_angle_deg) {
  GunSurface s;
  s.workpiece_faces = mesh.num_faces();
  s.strip_width_mm = width;
  const Points dirs = smoothed_vertex_directions(mesh, topo, smoothing);
  // The same smoothing on the mesh cut open along its creases: one vertex per corner group.
  Index groups = 0;
  const std::vector<Index> group = corner_groups(mesh, topo, crease_angle_deg, &groups);
  s.crease_edges = static_cast<Index>(crease_edges(mesh, topo, crease_angle_deg).size());
  const Mesh split = cut_along(mesh, group, groups);
  const Points group_dirs = smoothed_vertex_directions(split, build_topology(split), smoothing);
  std::vector<Eigen::Vector3d> corner_dirs;
  corner_dirs.reserve(static_cast<size_t>(mesh.num_faces()) * 3);
  for (Index f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) corner_dirs.emplace_back(group_dirs.row(group[3 * f + k]));
  auto corner_dir = [&](Index f, Index v) -> Eigen::Vector3d {
    for (int k = 0; k < 3; ++k)
      if (mesh.faces(f, k) == v) return group_dirs.row(group[3 * f + k]);
    return dirs.row(v);
  };
  std::vector<Eigen::Vector3d> verts;
  std::vector<Eigen::Vector3d> vdirs;
  std::vector<std::array<Index, 3>> faces;
  std::vector<Index>& source = s.source_face;
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    verts.emplace_back(mesh.vertices.row(v));
    vdirs.emplace_back(dirs.row(v));
  }
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    faces.push_back({mesh.faces(f, 0), mesh.faces(f, 1), mesh.faces(f, 2)});
    source.push_back(f);
  }

  if (width > 0 && !topo.boundary_edges.empty()) {
    const Points fn = face_normals(mesh);
    // Outward in-plane unit vector and face normal of each boundary edge, keyed by start vertex.
    std::vector<std::pair<Index, size_t>> by_start;
    for (size_t e = 0; e < topo.boundary_edges.size(); ++e) by_start.emplace_back(topo.boundary_edges[e][0], e);
    std::sort(by_start.begin(), by_start.end());
    auto edge_from = [&](Index v, Index to) -> size_t {
      auto it = std::lower_bound(by_start.begin(), by_start.end(), std::make_pair(v, size_t{0}));
      for (; it != by_start.end() && it->first == v; ++it)
        if (topo.boundary_edges[it->second][1] == to) return it->second;
      return topo.boundary_edges.size();
    };
    auto outward = [&](size_t e) {
      const Eigen::Vector3d a = mesh.vertices.row(topo.boundary_edges[e][0]);
      const Eigen::Vector3d b = mesh.vertices.row(topo.boundary_edges[e][1]);
      const Eigen::Vector3d n = fn.row(topo.boundary_edge_faces[e]);
      return Eigen::Vector3d((b - a).cross(n).normalized());
    };
    auto add_vertex = [&](const Eigen::Vector3d& p, Index from) {
      verts.push_back(p);
      vdirs.push_back(dirs.row(from));
      return static_cast<Index>(verts.size() - 1);
    };
    for (const std::vector<Index>& loop : topo.boundary_loops) {
      const size_t m = loop.size();
      if (m < 2) continue;
      std::vector<size_t> edges(m);
      bool ok = true;
      for (size_t i = 0; i < m; ++i) {
        edges[i] = edge_from(loop[i], loop[(i + 1) % m]);
        ok = ok && edges[i] < topo.boundary_edges.size();
      }
      if (!ok) continue;  // an open chain (non-manifold vertex): no strip rather than a wrong one
      // Each boundary vertex gets one outer vertex at distance `width` along an outward
      // direction o_v. Along straight or gently curved stretches o_v is the edges' own outward
      // perpendicular, so the strip continues the boundary faces in their plane. At corners the
      // offset of a polyline folds over itself (inside a concave corner) or leaves a wedge open
      // (outside a convex one); smoothing o_v along the loop until no quad folds turns the
      // corner over a few edges instead, which keeps the strip one sheet without gaps.
      std::vector<Eigen::Vector3d> o(m), nv(m), p(m);
      for (size_t i = 0; i < m; ++i) {
        p[i] = mesh.vertices.row(loop[i]);
        nv[i] = dirs.row(loop[i]);
        o[i] = (outward(edges[(i + m - 1) % m]) + outward(edges[i])).normalized();
      }
      // Folded: a strip triangle that turns its back on the surface, or nearly degenerates
      // (its smallest corner sine under 0.05).
      auto bad_triangle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                             const Eigen::Vector3d& n) {
        const Eigen::Vector3d ab = b - a, ac = c - a, bc = c - b;
        const double twice_area = ab.cross(ac).dot(n);
        const double longest2 = std::max({ab.squaredNorm(), ac.squaredNorm(), bc.squaredNorm()});
        return twice_area <= 0.05 * longest2;
      };
      auto folded = [&] {
        for (size_t i = 0; i < m; ++i) {
          const size_t j = (i + 1) % m;
          const Eigen::Vector3d oi = p[i] + width * o[i], oj = p[j] + width * o[j];
          const Eigen::Vector3d n = (nv[i] + nv[j]).normalized();
          if (bad_triangle(p[j], p[i], oi, n) || bad_triangle(p[j], oi, oj, n)) return true;
        }
        return false;
      };
      std::vector<Eigen::Vector3d> next(m);
      for (int round = 0; round < 4000 && folded(); ++round) {
        for (size_t i = 0; i < m; ++i) {
          Eigen::Vector3d q = o[(i + m - 1) % m] + 2 * o[i] + o[(i + 1) % m];
          q -= q.dot(nv[i]) * nv[i];  // stay in the tangent plane
          next[i] = q.norm() > 0 ? Eigen::Vector3d(q.normalized()) : o[i];
        }
        std::swap(o, next);
      }
      std::vector<Index> outer(m);
      for (size_t i = 0; i < m; ++i) outer[i] = add_vertex(p[i] + width * o[i], loop[i]);
      for (size_t i = 0; i < m; ++i) {
        const size_t j = (i + 1) % m;
        // The quad lies to the right of a -> b, so it runs b -> a to match the face's winding.
        faces.push_back({loop[j], loop[i], outer[i]});
        faces.push_back({loop[j], outer[i], outer[j]});
        const Index from = topo.boundary_edge_faces[edges[i]];
        source.push_back(from);
        source.push_back(from);
        // The strip continues its boundary face: its guns take that face's side of any crease.
        const Eigen::Vector3d di = corner_dir(from, loop[i]), dj = corner_dir(from, loop[j]);
        for (const Eigen::Vector3d& v : {dj, di, di, dj, di, dj}) corner_dirs.push_back(v);
      }
    }
  }
  s.mesh.vertices.resize(static_cast<Index>(verts.size()), 3);
  s.vertex_directions.resize(static_cast<Index>(verts.size()), 3);
  for (size_t v = 0; v < verts.size(); ++v) {
    s.mesh.vertices.row(static_cast<Index>(v)) = verts[v];
    s.vertex_directions.row(static_cast<Index>(v)) = vdirs[v];
  }
  s.corner_directions.resize(static_cast<Index>(corner_dirs.size()), 3);
  for (size_t c = 0; c < corner_dirs.size(); ++c) s.corner_directions.row(static_cast<Index>(c)) = corner_dirs[c];
  s.mesh.faces.resize(static_cast<Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) s.mesh.faces(static_cast<Index>(f), k) = faces[f][k];
  s.topology = build_topology(s.mesh);
  return s;
}

/// The mesh cut open between its corner groups (corner_groups: along the convex creases): one
/// vertex per group, the same faces.
Mesh cut_along(const Mesh& mesh, const std::vector<Index>& group, Index groups) {
  Mesh cut;
  cut.vertices.resize(groups, 3);
  cut.faces.resize(mesh.num_faces(), 3);
  for (Index f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      cut.faces(f, k) = group[3 * f + k];
      cut.vertices.row(group[3 * f + k]) = mesh.vertices.row(mesh.faces(f, k));
    }
  return cut;
}

}  // namespace

GunSurface build_gun_surface(const Mesh& mesh, const MeshTopology& topo, double width, int smoothing,
                             double crease_angle_deg, bool strips_at_creases) {
  if (!strips_at_creases || !(crease_angle_deg < 180)) return build_on(mesh, topo, width, smoothing, crease_angle_deg);
  // Each face side of a convex crease is then an edge like a sheet's boundary and gets its strip
  // beyond the crease, in its own plane, in the air outside the part.
  Index groups = 0;
  const std::vector<Index> group = corner_groups(mesh, topo, crease_angle_deg, &groups);
  const Mesh cut = cut_along(mesh, group, groups);
  GunSurface s = build_on(cut, build_topology(cut), width, smoothing, 180);
  s.crease_edges = static_cast<Index>(crease_edges(mesh, topo, crease_angle_deg).size());
  return s;
}

bool GunLayoutOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(finest_spacing_mm > 0) || !std::isfinite(finest_spacing_mm))
    why << "finest_spacing_mm must be a positive number of mm, got " << finest_spacing_mm;
  else if (levels < 1 || levels > 8)
    why << "levels must lie in [1, 8], got " << levels;
  else if (std::string t; !turk.validate(&t))
    why << "turk." << t;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

double GunLayoutOptions::spacing(int level) const {
  return finest_spacing_mm * std::pow(std::sqrt(2.0), levels - 1 - level);
}

GunLevel GunLevel::select(const std::vector<Index>& keep) const {
  GunLevel g;
  g.spacing_mm = spacing_mm;
  g.turk = turk;
  const Index n = static_cast<Index>(keep.size());
  g.base.resize(n, 3);
  g.direction.resize(n, 3);
  for (Index k = 0; k < n; ++k) {
    g.base.row(k) = base.row(keep[k]);
    g.direction.row(k) = direction.row(keep[k]);
    if (!on_strip.empty()) g.on_strip.push_back(on_strip[keep[k]]);
    if (!workpiece_face.empty()) g.workpiece_face.push_back(workpiece_face[keep[k]]);
  }
  g.interval = interval.select(keep);
  return g;
}

Index add_crease_guns(const Mesh& mesh, const MeshTopology& topo, double angle_deg, GunLevel& level) {
  const Points fn = face_normals(mesh);
  const double limit = std::cos(angle_deg * std::numbers::pi / 180);
  std::vector<Eigen::Vector3d> base, dir;
  std::vector<Index> face;
  for (Index f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Index g = topo.face_neighbors(f, k);
      if (g <= f || fn.row(f).dot(fn.row(g)) >= limit) continue;
      const Eigen::Vector3d a = mesh.corner(f, k), b = mesh.corner(f, (k + 1) % 3);
      Index far = -1;
      for (int kk = 0; kk < 3; ++kk)
        if (mesh.faces(g, kk) != mesh.faces(f, k) && mesh.faces(g, kk) != mesh.faces(f, (k + 1) % 3))
          far = mesh.faces(g, kk);
      if (far < 0 || (mesh.vertices.row(far).transpose() - a).dot(fn.row(f).transpose()) >= 0) continue;  // concave
      const Eigen::Vector3d n = (fn.row(f) + fn.row(g)).normalized().transpose();
      const int pieces = std::max(1, static_cast<int>(std::lround((b - a).norm() / level.spacing_mm)));
      for (int q = 0; q < pieces; ++q) {
        base.push_back(a + (b - a) * ((q + 0.5) / pieces));
        dir.push_back(n);
        face.push_back(f);
      }
    }
  const Index n0 = level.size(), n = n0 + static_cast<Index>(base.size());
  level.base.conservativeResize(n, 3);
  level.direction.conservativeResize(n, 3);
  for (size_t k = 0; k < base.size(); ++k) {
    level.base.row(n0 + static_cast<Index>(k)) = base[k].transpose();
    level.direction.row(n0 + static_cast<Index>(k)) = dir[k].transpose();
    level.on_strip.push_back(0);
    level.workpiece_face.push_back(face[k]);
  }
  return static_cast<Index>(base.size());
}

Points interpolate_directions(const GunSurface& surface, const SurfacePoints& pts) {
  Points n(pts.size(), 3);
  for (Index i = 0; i < pts.size(); ++i) {
    const Index f = pts.face[i];
    Eigen::RowVector3d d = Eigen::RowVector3d::Zero();
    const bool corners = surface.corner_directions.rows() == 3 * surface.mesh.num_faces();
    for (int k = 0; k < 3; ++k)
      d += pts.barycentric(i, k) * (corners ? surface.corner_directions.row(3 * f + k)
                                            : surface.vertex_directions.row(surface.mesh.faces(f, k)));
    const double len = d.norm();
    n.row(i) = len > 0 ? Eigen::RowVector3d(d / len) : Eigen::RowVector3d(pts.normal.row(i));
  }
  return n;
}

std::vector<GunLevel> make_gun_levels(const GunSurface& surface, const GunLayoutOptions& opt) {
  std::vector<GunLevel> levels(static_cast<size_t>(opt.levels));
  const int first = opt.finest_only ? opt.levels - 1 : 0;
  for (int l = first; l < opt.levels; ++l) {
    TurkOptions t = opt.turk;
    t.spacing_mm = opt.spacing(l);
    // Streams counted from the finest level: a level's guns do not depend on how many coarser
    // levels there are.
    t.seed = derive_seed(opt.seed, 100 + static_cast<std::uint64_t>(opt.levels - 1 - l));
    GunLevel& g = levels[static_cast<size_t>(l)];
    g.spacing_mm = t.spacing_mm;
    const SurfacePoints pts = distribute_points(surface.mesh, surface.topology, t, &g.turk);
    g.base = pts.position;
    g.direction = interpolate_directions(surface, pts);
    g.on_strip.resize(static_cast<size_t>(pts.size()));
    g.workpiece_face.resize(static_cast<size_t>(pts.size()));
    for (Index i = 0; i < pts.size(); ++i) {
      g.on_strip[i] = pts.face[i] >= surface.workpiece_faces ? 1 : 0;
      g.workpiece_face[i] = surface.source_face[pts.face[i]];
    }
  }
  return levels;
}

}  // namespace sprayplan
