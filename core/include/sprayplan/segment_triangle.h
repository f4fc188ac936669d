#pragma once
// The exact segment–triangle test behind SPEC §2's occlusion rule, in double precision: the
// oracle backend, the EGL backend's CPU decisions and its exact fallback all answer with this
// one function, so that where they must agree they round alike. (bench/recompute_check keeps
// its own on purpose: it is the independent recomputation.)

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross()
#include <cmath>
#include <limits>

namespace sprayplan {

/// Möller–Trumbore: the distance along the unit direction d from o to where the ray meets
/// triangle (v0, v1, v2), or +infinity when it misses, runs parallel to the plane or meets it
/// behind o. A hit exactly on an edge counts, on either side.
inline double ray_triangle_distance(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& v0,
                                    const Eigen::Vector3d& v1, const Eigen::Vector3d& v2) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d e1 = v1 - v0, e2 = v2 - v0;
  const Eigen::Vector3d p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-300) return kInf;
  const double inv = 1 / det;
  const Eigen::Vector3d t = o - v0;
  const double u = t.dot(p) * inv;
  if (u < 0 || u > 1) return kInf;
  const Eigen::Vector3d q = t.cross(e1);
  const double v = d.dot(q) * inv;
  if (v < 0 || u + v > 1) return kInf;
  const double dist = e2.dot(q) * inv;
  return dist > 0 ? dist : kInf;
}

}  // namespace sprayplan
