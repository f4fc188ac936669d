#include "sprayplan/sampling.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "sprayplan/random.h"
#include "sprayplan/spatial_hash.h"

namespace sprayplan {

bool TurkOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(spacing_mm > 0) || !std::isfinite(spacing_mm))
    why << "spacing_mm must be a positive number of mm, got " << spacing_mm;
  else if (iterations < 0)
    why << "iterations must be >= 0, got " << iterations;
  else if (!(repulsion_radius >= 1.0 && repulsion_radius <= 3.0))
    why << "repulsion_radius must lie in [1, 3], got " << repulsion_radius;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

namespace {

Eigen::Vector3d barycentric(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                            const Eigen::Vector3d& q) {
  const Eigen::Vector3d v0 = b - a, v1 = c - a, v2 = q - a;
  const double d00 = v0.dot(v0), d01 = v0.dot(v1), d11 = v1.dot(v1), d20 = v2.dot(v0), d21 = v2.dot(v1);
  const double denom = d00 * d11 - d01 * d01;
  if (!(denom > 0)) return Eigen::Vector3d(1.0 / 3, 1.0 / 3, 1.0 / 3);
  const double v = (d11 * d20 - d01 * d21) / denom;
  const double w = (d00 * d21 - d01 * d20) / denom;
  return Eigen::Vector3d(1 - v - w, v, w);
}

Eigen::Vector3d clamp_barycentric(Eigen::Vector3d l) {
  l = l.cwiseMax(0.0);
  const double s = l.sum();
  return s > 0 ? Eigen::Vector3d(l / s) : Eigen::Vector3d(1.0 / 3, 1.0 / 3, 1.0 / 3);
}

/// In-plane unit vector of face f perpendicular to its edge (a, b), pointing into the face.
Eigen::Vector3d inward(const Mesh& mesh, Index f, Index va, Index vb) {
  Index opposite = mesh.faces(f, 0);
  for (int k = 0; k < 3; ++k)
    if (mesh.faces(f, k) != va && mesh.faces(f, k) != vb) opposite = mesh.faces(f, k);
  const Eigen::Vector3d a = mesh.vertices.row(va), b = mesh.vertices.row(vb), o = mesh.vertices.row(opposite);
  const Eigen::Vector3d e = (b - a).normalized();
  Eigen::Vector3d in = (o - a) - (o - a).dot(e) * e;
  const double len = in.norm();
  return len > 0 ? Eigen::Vector3d(in / len) : Eigen::Vector3d::Zero();
}

struct Located {
  Index face;
  Eigen::Vector3d bary;
};

/// Moves a point by `delta` (a vector in the plane of face f) along the surface, unfolding the
/// path across edges (Turk's way of keeping points on the mesh). Stops at boundary and
/// non-manifold edges.
Located walk(const Mesh& mesh, const MeshTopology& topo, Index f, Eigen::Vector3d lp, Eigen::Vector3d delta) {
  for (int step = 0; step < 64; ++step) {
    const Eigen::Vector3d a = mesh.corner(f, 0), b = mesh.corner(f, 1), c = mesh.corner(f, 2);
    const Eigen::Vector3d p = lp[0] * a + lp[1] * b + lp[2] * c;
    const Eigen::Vector3d lq = barycentric(a, b, c, p + delta);
    if (lq.minCoeff() >= -1e-12) return {f, clamp_barycentric(lq)};
    double tmin = 1.0;
    int kmin = 0;
    for (int k = 0; k < 3; ++k) {
      if (lq[k] >= 0) continue;
      const double lpk = std::max(lp[k], 0.0);
      const double t = lpk / (lpk - lq[k]);
      if (t < tmin) tmin = t, kmin = k;
    }
    Eigen::Vector3d lc = clamp_barycentric(lp + tmin * (lq - lp));
    lc[kmin] = 0;
    lc = clamp_barycentric(lc);
    const int edge = (kmin + 1) % 3;
    const Index g = topo.face_neighbors(f, edge);
    if (g < 0) return {f, lc};
    const Index va = mesh.faces(f, edge), vb = mesh.faces(f, (edge + 1) % 3);
    const Eigen::Vector3d e = (mesh.vertices.row(vb) - mesh.vertices.row(va)).normalized();
    const Eigen::Vector3d rest = (1 - tmin) * delta;
    delta = rest.dot(e) * e - rest.dot(inward(mesh, f, va, vb)) * inward(mesh, g, va, vb);
    // Express the crossing point in g's corners: it lies on the shared edge.
    const Eigen::Vector3d pc = lc[0] * a + lc[1] * b + lc[2] * c;
    lp = clamp_barycentric(barycentric(mesh.corner(g, 0), mesh.corner(g, 1), mesh.corner(g, 2), pc));
    f = g;
  }
  return {f, lp};
}

/// Boundary edges as a repelling mirror: probes along each edge let the spatial hash find the
/// edges near a point.
struct BoundaryMirror {
  std::vector<Eigen::Vector3d> a, b, in;  // edge end points and inward in-plane unit vector
  Points probes;
  std::vector<Index> probe_edge;
  SpatialHash hash{1.0};
};

}  // namespace

SurfacePoints distribute_points(const Mesh& mesh, const MeshTopology& topo, const TurkOptions& opt,
                                TurkSummary* summary) {
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::VectorXd areas = face_areas(mesh);
  const Points fnormals = face_normals(mesh);
  const double total = areas.sum();
  const Index n = static_cast<Index>(std::llround(total / (opt.spacing_mm * opt.spacing_mm)));

  SurfacePoints out;
  out.face.resize(static_cast<size_t>(n));
  out.barycentric.resize(n, 3);
  out.position.resize(n, 3);
  out.normal.resize(n, 3);
  TurkSummary sum;
  sum.points = n;
  if (n == 0 || total <= 0) {
    if (summary) *summary = sum;
    return out;
  }

  // Area-weighted seeding.
  std::vector<double> cdf(static_cast<size_t>(mesh.num_faces()));
  double acc = 0;
  for (Index f = 0; f < mesh.num_faces(); ++f) cdf[f] = (acc += areas[f]);
  Random rng(opt.seed);
  for (Index i = 0; i < n; ++i) {
    const double u = rng.uniform() * acc;
    const Index f = static_cast<Index>(
        std::min<std::ptrdiff_t>(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin(), mesh.num_faces() - 1));
    const double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
    out.face[i] = f;
    out.barycentric.row(i) << 1 - r1, r1 * (1 - r2), r1 * r2;
  }
  // Number the points along a space-filling curve, so that neighbours have nearby indices and
  // the repulsion loop reads memory nearly in order.
  {
    Points start(n, 3);
    for (Index i = 0; i < n; ++i) {
      const Index f = out.face[i];
      start.row(i) = out.barycentric(i, 0) * mesh.vertices.row(mesh.faces(f, 0)) +
                     out.barycentric(i, 1) * mesh.vertices.row(mesh.faces(f, 1)) +
                     out.barycentric(i, 2) * mesh.vertices.row(mesh.faces(f, 2));
    }
    const Eigen::AlignedBox3d box = bounding_box(mesh);
    const double cell = 2 * opt.spacing_mm;
    std::vector<std::pair<std::uint64_t, Index>> code(static_cast<size_t>(n));
    for (Index i = 0; i < n; ++i) {
      std::uint64_t m = 0;
      for (int c = 0; c < 3; ++c) {
        const auto q = static_cast<std::uint64_t>(std::max(0.0, (start(i, c) - box.min()[c]) / cell));
        for (int b = 0; b < 21; ++b) m |= ((q >> b) & 1u) << (3 * b + c);
      }
      code[i] = {m, i};
    }
    std::sort(code.begin(), code.end());
    std::vector<Index> face(static_cast<size_t>(n));
    Points bary(n, 3);
    for (Index k = 0; k < n; ++k) {
      face[k] = out.face[code[k].second];
      bary.row(k) = out.barycentric.row(code[k].second);
    }
    out.face = std::move(face);
    out.barycentric = std::move(bary);
  }
  auto update_positions = [&] {
#pragma omp parallel for schedule(static)
    for (Index i = 0; i < n; ++i) {
      const Index f = out.face[i];
      out.position.row(i) = out.barycentric(i, 0) * mesh.vertices.row(mesh.faces(f, 0)) +
                            out.barycentric(i, 1) * mesh.vertices.row(mesh.faces(f, 1)) +
                            out.barycentric(i, 2) * mesh.vertices.row(mesh.faces(f, 2));
    }
  };
  update_positions();

  const double h = opt.spacing_mm * std::sqrt(2.0 / std::sqrt(3.0));  // hexagonal neighbour distance
  const double radius = opt.repulsion_radius * h;

  BoundaryMirror mirror;
  mirror.hash = SpatialHash(radius);
  {
    std::vector<Eigen::Vector3d> probes;
    for (size_t e = 0; e < topo.boundary_edges.size(); ++e) {
      const Index va = topo.boundary_edges[e][0], vb = topo.boundary_edges[e][1];
      const Eigen::Vector3d a = mesh.vertices.row(va), b = mesh.vertices.row(vb);
      mirror.a.push_back(a);
      mirror.b.push_back(b);
      mirror.in.push_back(inward(mesh, topo.boundary_edge_faces[e], va, vb));
      const int pieces = std::max(1, static_cast<int>(std::ceil((b - a).norm() / (0.25 * radius))));
      for (int k = 0; k <= pieces; ++k) {
        probes.push_back(a + (b - a) * (static_cast<double>(k) / pieces));
        mirror.probe_edge.push_back(static_cast<Index>(e));
      }
    }
    mirror.probes.resize(static_cast<Index>(probes.size()), 3);
    for (size_t k = 0; k < probes.size(); ++k) mirror.probes.row(static_cast<Index>(k)) = probes[k];
    mirror.hash.build(mirror.probes);
  }
  // Faces that can hold a point within `radius` of the boundary; points on other faces skip the
  // mirror query (most points are far from any boundary).
  std::vector<char> near_boundary(static_cast<size_t>(mesh.num_faces()), 0);
  if (!mirror.a.empty()) {
    // The cell is sized by the faces' typical diameter, not the largest: one sliver a metre
    // long (a corrupt coordinate) would otherwise put every probe into a few cells and make
    // this loop faces × probes. The few faces larger than the cell test the probes one by one
    // against their box, grown by the radius.
    std::vector<double> diameter(static_cast<size_t>(mesh.num_faces()));
    for (Index f = 0; f < mesh.num_faces(); ++f) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d = std::max(d, (mesh.corner(f, k) - mesh.corner(f, (k + 1) % 3)).norm());
      diameter[static_cast<size_t>(f)] = d;
    }
    std::vector<double> sorted = diameter;
    const auto q = sorted.begin() + static_cast<std::ptrdiff_t>(0.99 * static_cast<double>(sorted.size() - 1));
    std::nth_element(sorted.begin(), q, sorted.end());
    const double typical = std::max(*q, 4 * radius);
    const double reach = radius + typical;
    SpatialHash coarse(reach);
    coarse.build(mirror.probes);
#pragma omp parallel for schedule(dynamic, 256)
    for (Index f = 0; f < mesh.num_faces(); ++f) {
      if (diameter[static_cast<size_t>(f)] <= typical) {
        const Eigen::Vector3d c = (mesh.corner(f, 0) + mesh.corner(f, 1) + mesh.corner(f, 2)) / 3;
        coarse.for_each_within(
            c, radius + diameter[static_cast<size_t>(f)], [&](Index, double) { near_boundary[f] = 1; }, nullptr);
        continue;
      }
      Eigen::AlignedBox3d box;
      for (int k = 0; k < 3; ++k) box.extend(mesh.corner(f, k));
      box.min().array() -= radius;
      box.max().array() += radius;
      for (Index k = 0; k < mirror.probes.rows() && !near_boundary[f]; ++k)
        if (box.contains(mirror.probes.row(k).transpose())) near_boundary[f] = 1;
    }
  }

  constexpr int kMaxNear = 64;
  SpatialHash hash(radius);
  std::vector<Eigen::Vector3d> force(static_cast<size_t>(n));
  const double max_move = 0.25 * h;
  for (int it = 0; it < opt.iterations; ++it) {
    hash.build(out.position);
    // A constant step (with the move capped below) settled the lattice faster than shrinking
    // schedules did: at 40 rounds the nearest-neighbour CV on a plane is 0.042.
    const double step = 0.5 * h;
    std::uint64_t tests = 0;
#pragma omp parallel for schedule(static) reduction(+ : tests)
    for (Index i = 0; i < n; ++i) {
      const Eigen::Vector3d p = out.position.row(i);
      const Eigen::Vector3d ni = fnormals.row(out.face[i]);
      Eigen::Vector3d fsum = Eigen::Vector3d::Zero();
      Index near[kMaxNear];
      int nnear = 0;
      auto repel = [&](const Eigen::Vector3d& q) {
        const Eigen::Vector3d v = p - q;
        const double d = v.norm();
        if (d >= radius || d <= 1e-12) return;
        const double w = 1.0 - d / radius;
        fsum += (w * w / d) * v;
      };
      hash.for_each_within(
          p, radius,
          [&](Index j, double) {
            if (opt.ignore_opposite_faces && fnormals.row(out.face[j]).dot(ni) <= 0) return;
            if (nnear < kMaxNear) near[nnear++] = j;
            if (j != i) repel(out.position.row(j).transpose());
          },
          &tests);
      if (near_boundary[out.face[i]]) {
        // A boundary acts as a mirror: the reflections of the point and of its neighbours
        // across each nearby boundary edge's line repel like points, so the boundary row sees
        // the same surroundings as an interior point and keeps half a spacing from the edge.
        Index edges[16];
        int nedges = 0;
        mirror.hash.for_each_within(
            p, radius,
            [&](Index k, double) {
              const Index e = mirror.probe_edge[k];
              for (int s = 0; s < nedges; ++s)
                if (edges[s] == e) return;
              if (nedges < 16) edges[nedges++] = e;
            },
            &tests);
        for (int s = 0; s < nedges; ++s) {
          const Index e = edges[s];
          const Eigen::Vector3d& a = mirror.a[e];
          const Eigen::Vector3d& in = mirror.in[e];
          const Eigen::Vector3d ab = mirror.b[e] - a;
          // Only edges whose segment is the nearest boundary for this point reflect: the line
          // beyond a corner would mirror points that are still inside.
          const double t = (p - a).dot(ab) / ab.squaredNorm();
          if (t < 0 || t > 1) continue;
          for (int q = 0; q < nnear; ++q) {
            const Eigen::Vector3d pj = out.position.row(near[q]).transpose();
            const double side = (pj - a).dot(in);
            if (side < 0) continue;
            repel(pj - 2 * side * in);
          }
        }
      }
      fsum -= fsum.dot(ni) * ni;  // move within the tangent plane
      Eigen::Vector3d move = step * fsum;
      const double len = move.norm();
      if (len > max_move) move *= max_move / len;
      force[i] = move;
    }
    sum.neighbour_tests += tests;
#pragma omp parallel for schedule(static)
    for (Index i = 0; i < n; ++i) {
      const Located loc = walk(mesh, topo, out.face[i], out.barycentric.row(i).transpose(), force[i]);
      out.face[i] = loc.face;
      out.barycentric.row(i) = loc.bary.transpose();
    }
    update_positions();
    sum.iterations = it + 1;
  }
  for (Index i = 0; i < n; ++i) out.normal.row(i) = fnormals.row(out.face[i]);
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (summary) *summary = sum;
  return out;
}

Eigen::VectorXd nearest_neighbour_distances(const Points& points, double cell_mm) {
  SpatialHash hash(cell_mm);
  hash.build(points);
  Eigen::VectorXd nn(points.rows());
#pragma omp parallel for schedule(static)
  for (Index i = 0; i < static_cast<Index>(points.rows()); ++i) {
    double best = std::numeric_limits<double>::infinity();
    hash.for_each_within(
        points.row(i).transpose(), cell_mm,
        [&](Index j, double d2) {
          if (j != i) best = std::min(best, d2);
        },
        nullptr);
    nn[i] = std::sqrt(best);
  }
  return nn;
}

Eigen::VectorXd interpolate_vertex_field(const Mesh& mesh, const SurfacePoints& points, const Eigen::VectorXd& field) {
  Eigen::VectorXd out(points.size());
  for (Index i = 0; i < points.size(); ++i) {
    const Index f = points.face[i];
    out[i] = points.barycentric(i, 0) * field[mesh.faces(f, 0)] + points.barycentric(i, 1) * field[mesh.faces(f, 1)] +
             points.barycentric(i, 2) * field[mesh.faces(f, 2)];
  }
  return out;
}

}  // namespace sprayplan
