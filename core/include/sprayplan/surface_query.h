#pragma once
// Geometric queries against the workpiece itself: the first hit along a ray, the distance from
// a point to the surface, and the number of crossings along a ray (for inside/outside tests).
// Admissible guns (admissible.h) and the orientation of closed solids (orientation.h) stand on
// these. Embree 3 answers them; hits are then refined in double precision where that matters.
// Every query is thread-safe on a constructed object.

#include <memory>

#include "sprayplan/mesh.h"

namespace sprayplan {

class SurfaceQuery {
 public:
  explicit SurfaceQuery(const Mesh& mesh);
  ~SurfaceQuery();
  SurfaceQuery(const SurfaceQuery&) = delete;
  SurfaceQuery& operator=(const SurfaceQuery&) = delete;

  /// Distance along the unit direction `dir` from `origin` to the first triangle hit in
  /// (t_near, t_far), or +infinity when there is none.
  double first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_near, double t_far) const;
  /// Distance from `p` to the nearest point of the surface, or `max_mm` when nothing is closer.
  double distance(const Eigen::Vector3d& p, double max_mm) const;
  /// Triangles the ray from `origin` along `dir` crosses beyond t_near (each hit counted once).
  int crossings(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_near) const;

  const Mesh& mesh() const { return mesh_; }

 private:
  struct Scene;
  Mesh mesh_;
  std::unique_ptr<Scene> scene_;
};

/// The point of triangle (a, b, c) nearest to p (Ericson, Real-Time Collision Detection §5.1.5).
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c);

}  // namespace sprayplan
