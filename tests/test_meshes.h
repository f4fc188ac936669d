#pragma once
// Small meshes built inside the tests, independent of the shape generators under test.

#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan::test {

/// A w × h plane in z = 0 centred at the origin, normals +z, cells of about `edge` mm.
inline Mesh grid_plane(double w, double h, double edge) {
  const int nx = std::max(1, static_cast<int>(std::lround(w / edge)));
  const int ny = std::max(1, static_cast<int>(std::lround(h / edge)));
  Mesh m;
  m.vertices.resize((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.vertices.row(j * (nx + 1) + i) << -w / 2 + w * i / nx, -h / 2 + h * j / ny, 0;
  m.faces.resize(2 * nx * ny, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      m.faces.row(f++) << a, b, d;
      m.faces.row(f++) << a, d, c;
    }
  return m;
}

/// An arc of a cylinder of radius r around the y axis, `length` long, `arc_deg` wide, centred on
/// +z, normals pointing outwards.
inline Mesh cylinder_arc(double r, double length, double arc_deg, double edge) {
  const double arc = arc_deg * std::numbers::pi / 180;
  Mesh m = grid_plane(arc * r, length, edge);
  for (Index v = 0; v < m.num_vertices(); ++v) {
    const double phi = m.vertices(v, 0) / r, y = m.vertices(v, 1);
    m.vertices.row(v) << r * std::sin(phi), y, r * std::cos(phi);
  }
  // The grid's +z normal becomes the outward radial direction under this map only if the
  // winding is reversed: x maps to the +x side while y stays, so (x, y) -> (x, y, outward) keeps
  // orientation; check: d/dphi = (cos, 0, -sin), d/dy = (0, 1, 0), cross = (sin, 0, cos) outward.
  return m;
}

}  // namespace sprayplan::test

namespace sprayplan::test {

/// A U-channel coated on its inside: floor z = 0 for |x| ≤ width/2, walls x = ±width/2 up to
/// `height`, `length` along y (centred), cells of about `edge` mm. Normals point into the channel.
inline Mesh u_channel(double width, double height, double length, double edge) {
  const double total = 2 * height + width;
  Mesh m = grid_plane(total, length, edge);
  for (Index v = 0; v < m.num_vertices(); ++v) {
    const double u = m.vertices(v, 0) + total / 2;  // arc length from the top of the left wall
    double x, z;
    if (u <= height) {
      x = -width / 2, z = height - u;
    } else if (u <= height + width) {
      x = -width / 2 + (u - height), z = 0;
    } else {
      x = width / 2, z = u - height - width;
    }
    m.vertices.row(v) << x, m.vertices(v, 1), z;
  }
  // The grid's +z side maps to the channel's outside (d/du × d/dy on the floor is (1,0,0)×(0,1,0)
  // = +z, outward for the left wall... check the floor: it must face +z, the inside).
  const Points fn = face_normals(m);
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d c = (m.corner(f, 0) + m.corner(f, 1) + m.corner(f, 2)) / 3;
    if (std::abs(c.z()) < 1e-9 && fn(f, 2) < 0) {
      flip_orientation(m);
      break;
    }
  }
  return m;
}

}  // namespace sprayplan::test

namespace sprayplan::test {

/// `plate` plus one triangle hovering over it: corners (-15, -15), (15, -15), (0, 15) at
/// height `height` above z = 0, wound to face +z like the plate. Between guns standing about
/// 48.75 mm over the plate and the plate, it casts a shadow of a few hundred mm².
inline Mesh with_overhang(Mesh plate, double height = 20) {
  const Index v0 = plate.num_vertices();
  plate.vertices.conservativeResize(v0 + 3, 3);
  plate.vertices.row(v0) << -15, -15, height;
  plate.vertices.row(v0 + 1) << 15, -15, height;
  plate.vertices.row(v0 + 2) << 0, 15, height;
  plate.faces.conservativeResize(plate.num_faces() + 1, 3);
  plate.faces.row(plate.num_faces() - 1) << v0, v0 + 1, v0 + 2;
  return plate;
}

}  // namespace sprayplan::test

namespace sprayplan::test {

/// A closed axis-aligned box [lo, hi], each face a grid of cells of about `edge` mm, normals
/// pointing out of the box (vertices are not shared between faces: weld if needed).
inline Mesh box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double edge) {
  Mesh out;
  std::vector<Eigen::Vector3d> verts;
  std::vector<Eigen::Vector3i> faces;
  const Eigen::Vector3d size = hi - lo;
  // Face (axis, side): u and v axes chosen so that u × v points outward.
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      int u = (axis + 1) % 3, v = (axis + 2) % 3;
      if (side == 0) std::swap(u, v);
      const int nu = std::max(1, static_cast<int>(std::lround(size[u] / edge)));
      const int nv = std::max(1, static_cast<int>(std::lround(size[v] / edge)));
      const int first = static_cast<int>(verts.size());
      for (int j = 0; j <= nv; ++j)
        for (int i = 0; i <= nu; ++i) {
          Eigen::Vector3d p;
          p[axis] = side ? hi[axis] : lo[axis];
          p[u] = lo[u] + size[u] * i / nu;
          p[v] = lo[v] + size[v] * j / nv;
          verts.push_back(p);
        }
      for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
          const int a = first + j * (nu + 1) + i, b = a + 1, c = a + nu + 1, d = c + 1;
          faces.emplace_back(a, b, d);
          faces.emplace_back(a, d, c);
        }
    }
  out.vertices.resize(static_cast<Index>(verts.size()), 3);
  for (size_t k = 0; k < verts.size(); ++k) out.vertices.row(static_cast<Index>(k)) = verts[k];
  out.faces.resize(static_cast<Index>(faces.size()), 3);
  for (size_t k = 0; k < faces.size(); ++k) out.faces.row(static_cast<Index>(k)) = faces[k];
  return out;
}

/// Merges vertices closer than `tol` (the boxes above repeat their edge vertices).
inline Mesh welded(const Mesh& m, double tol = 1e-9) {
  Mesh out;
  std::vector<Index> map(static_cast<size_t>(m.num_vertices()));
  std::vector<Eigen::Vector3d> kept;
  for (Index v = 0; v < m.num_vertices(); ++v) {
    Index found = -1;
    for (size_t k = 0; k < kept.size() && found < 0; ++k)
      if ((kept[k] - m.vertices.row(v).transpose()).norm() < tol) found = static_cast<Index>(k);
    if (found < 0) found = static_cast<Index>(kept.size()), kept.emplace_back(m.vertices.row(v));
    map[v] = found;
  }
  out.vertices.resize(static_cast<Index>(kept.size()), 3);
  for (size_t k = 0; k < kept.size(); ++k) out.vertices.row(static_cast<Index>(k)) = kept[k];
  out.faces.resize(m.num_faces(), 3);
  for (Index f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) out.faces(f, k) = map[m.faces(f, k)];
  return out;
}

/// Appends b's vertices and faces to a.
inline Mesh joined(Mesh a, const Mesh& b) {
  const Index v0 = a.num_vertices(), f0 = a.num_faces();
  a.vertices.conservativeResize(v0 + b.num_vertices(), 3);
  a.vertices.bottomRows(b.num_vertices()) = b.vertices;
  a.faces.conservativeResize(f0 + b.num_faces(), 3);
  a.faces.bottomRows(b.num_faces()) = b.faces.array() + v0;
  return a;
}

/// Signed volume of a closed mesh (positive when its normals point outward).
inline double signed_volume(const Mesh& m) {
  double v = 0;
  for (Index f = 0; f < m.num_faces(); ++f) v += m.corner(f, 0).dot(m.corner(f, 1).cross(m.corner(f, 2))) / 6;
  return v;
}

/// A door skin: a w × h panel bowed outward (radius `bow_mm` across x) with a handle pocket, an
/// elliptical recess `depth` deep with semi-axes (a, b) centred at (cx, 0); vertex_mask is 1 in
/// the pocket (its flat floor and its walls), the region a coater masks.
inline Mesh door_skin_with_pocket(double w = 240, double h = 160, double edge = 3, double bow_mm = 1500, double cx = 30,
                                  double a = 40, double b = 18, double depth = 8) {
  Mesh m = grid_plane(w, h, edge);
  m.vertex_mask = Eigen::VectorXd::Zero(m.num_vertices());
  for (Index v = 0; v < m.num_vertices(); ++v) {
    const double x = m.vertices(v, 0), y = m.vertices(v, 1);
    const double e = std::hypot((x - cx) / a, y / b);  // < 1 inside the pocket's rim
    // The recess: a floor at e < 0.6, walls easing up to the rim with a smooth cosine.
    double z = 0;
    if (e < 0.6)
      z = -depth;
    else if (e < 1)
      z = -depth * 0.5 * (1 + std::cos(std::numbers::pi * (e - 0.6) / 0.4));
    m.vertices(v, 2) = z - x * x / (2 * bow_mm);
    m.vertex_mask[v] = e < 1 ? 1.0 : 0.0;
  }
  return m;
}

}  // namespace sprayplan::test
