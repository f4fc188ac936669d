#pragma once
// The workpiece's triangles in a uniform grid, for the EGL backend (internal to core/): which
// triangles can hide something inside a gun's view (llvmpipe transforms and bins every submitted
// triangle on the submitting thread, so this culling is most of the backend's speed), and the
// exact segment test against the triangles near a segment.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "sprayplan/mesh.h"
#include "sprayplan/segment_triangle.h"

namespace sprayplan {

/// A view's pyramid: apex at the gun, four side planes through it, a far plane across the axis.
struct Frustum {
  Eigen::Vector3d apex, axis;
  std::array<Eigen::Vector3d, 4> side;  // unit inward normals
  std::array<Eigen::Vector3d, 4> far_corners;
  double far_mm = 0;

  /// False only when the ball (centre c, radius r) lies wholly outside.
  bool meets(const Eigen::Vector3d& c, double r) const {
    const Eigen::Vector3d v = c - apex;
    const double along = v.dot(axis);
    if (along > far_mm + r || along < -r) return false;
    for (const Eigen::Vector3d& n : side)
      if (v.dot(n) < -r) return false;
    return true;
  }
};

/// Triangles binned by centroid into a uniform grid over the mesh's box, each with a bounding
/// sphere about its centroid; a triangle sits in exactly one cell, so a query never needs to
/// remove duplicates.
class TriangleGrid {
 public:
  /// `mesh` must outlive the grid. cell_mm 0: twice the mean edge length, grown until the grid
  /// has at most about 2 million cells.
  TriangleGrid(const Mesh& mesh, double cell_mm);

  /// Appends every face whose bounding sphere meets the frustum. Cells are visited row by
  /// row along x, each row clipped to the frustum's half-spaces first: a long view across a
  /// part spans thousands of cells of its bounding box but few of them lie inside.
  void cull(const Frustum& fr, std::vector<Index>& out) const;

  /// True when the segment from o to s crosses a triangle farther than tol_mm from s (SPEC §2),
  /// exactly, in double precision.
  bool occluded(const Eigen::Vector3d& o, const Eigen::Vector3d& s, double tol_mm) const;

  /// The same test against a list of faces (a view's culled triangles, which hold every face
  /// that can cross a segment from the gun to a sample inside the view).
  bool occluded(const Eigen::Vector3d& o, const Eigen::Vector3d& s, double tol_mm, const Index* faces,
                std::size_t count) const;

  /// The face nearest to p if one lies within max_mm of it, else -1: a sample's own face (a
  /// sample on an edge or a vertex gets one of the faces there; its neighbourhood holds the
  /// others).
  Index nearest_face(const Eigen::Vector3d& p, double max_mm) const;

  /// Whether faces a and b share a corner vertex.
  bool share_vertex(Index a, Index b) const {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        if (mesh_.faces(a, i) == mesh_.faces(b, j)) return true;
    return false;
  }

  /// True when face f belongs to a closed, consistently wound component and turns its back on
  /// the point g. Such a face can hide nothing from g that the component's faces turned towards
  /// g do not hide first: a segment from g (on the coated side) that crosses it has entered the
  /// solid through one of those. A back face of an open sheet is no such case — it hides what
  /// lies behind the sheet — so it is kept.
  bool faces_away_within_solid(Index f, const Eigen::Vector3d& g) const {
    return one_sided_[f] && normal_[f].dot(g - mesh_.corner(f, 0)) <= 0;
  }

  /// (v1 − v0) × (v2 − v0) of face f: its normal, scaled by twice its area.
  const Eigen::Vector3d& normal(Index f) const { return normal_[f]; }
  const Eigen::Vector3d& unit_normal(Index f) const { return unit_normal_[f]; }
  /// The face across edge k of face f (corner k to k + 1), or -1 at a boundary or a
  /// non-manifold edge.
  Index neighbour(Index f, int k) const { return neighbours_(f, k); }
  /// The smallest altitude of face f, mm.
  double min_altitude(Index f) const { return min_altitude_[f]; }
  Index corner(Index f, int c) const { return mesh_.faces(f, c); }
  const Mesh& mesh() const { return mesh_; }
  const Eigen::Vector3d& centre(Index f) const { return centre_[f]; }
  double radius(Index f) const { return radius_[f]; }

 private:
  std::array<int, 3> clamp_cell(const Eigen::Vector3d& p) const {
    std::array<int, 3> c;
    for (int k = 0; k < 3; ++k)
      c[k] = std::clamp(static_cast<int>(std::floor((p[k] - origin_[k]) / cell_)), 0, dims_[k] - 1);
    return c;
  }
  /// The cells overlapping [lo, hi]; false when none does.
  bool cell_range(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::array<int, 3>& c0,
                  std::array<int, 3>& c1) const {
    for (int k = 0; k < 3; ++k) {
      const double a = std::floor((lo[k] - origin_[k]) / cell_), b = std::floor((hi[k] - origin_[k]) / cell_);
      if (b < 0 || a > dims_[k] - 1 || !(a <= b)) return false;
      c0[k] = static_cast<int>(std::max(0.0, a));
      c1[k] = static_cast<int>(std::min<double>(dims_[k] - 1, b));
    }
    return true;
  }
  /// Calls fn(face) for the faces binned in the cells overlapping [lo, hi] until it returns true;
  /// returns whether it did.
  template <class Fn>
  bool any_face_in(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Fn&& fn) const {
    std::array<int, 3> c0, c1;
    if (!cell_range(lo, hi, c0, c1)) return false;
    for (int z = c0[2]; z <= c1[2]; ++z)
      for (int y = c0[1]; y <= c1[1]; ++y)
        for (int x = c0[0]; x <= c1[0]; ++x) {
          const std::int64_t cell = linear({x, y, z});
          for (std::int32_t k = begin_[cell]; k < begin_[cell + 1]; ++k)
            if (fn(faces_[k])) return true;
        }
    return false;
  }
  std::int64_t linear(const std::array<int, 3>& c) const {
    return (static_cast<std::int64_t>(c[2]) * dims_[1] + c[1]) * dims_[0] + c[0];
  }

  /// Face f crosses the ray o + t·d for some t in (0, t_max).
  bool blocks(Index f, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max) const {
    // The bounding sphere first: most faces miss the ray's line by far.
    const Eigen::Vector3d w = centre_[f] - o;
    const double along = w.dot(d);
    if (along < -radius_[f] || along > t_max + radius_[f] || (w - along * d).squaredNorm() > radius_[f] * radius_[f])
      return false;
    return ray_triangle_distance(o, d, mesh_.corner(f, 0), mesh_.corner(f, 1), mesh_.corner(f, 2)) < t_max;
  }

  const Mesh& mesh_;
  std::vector<Eigen::Vector3d> centre_;
  std::vector<double> radius_;
  std::vector<Eigen::Vector3d> normal_;  // (v1 − v0) × (v2 − v0), not normalised
  std::vector<Eigen::Vector3d> unit_normal_;
  std::vector<double> min_altitude_;
  Triangles neighbours_;
  std::vector<std::uint8_t> one_sided_;  // in a closed, consistently wound component
  double max_radius_ = 0, cell_ = 1, half_diagonal_ = 0;
  Eigen::Vector3d origin_;
  std::array<int, 3> dims_{1, 1, 1};
  std::vector<std::int32_t> begin_;  // CSR over cells
  std::vector<Index> faces_;
};

}  // namespace sprayplan
