#pragma once
// Small meshes built inside the tests, independent of the shape generators under test.

#include <cmath>
#include <numbers>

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
