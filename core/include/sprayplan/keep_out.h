#pragma once
// Keep-out volumes (docs/calibration.md): fixtures, clamps, the robot's limits, where no gun
// may stand. They join the admissible-gun rule of SPEC §2 (admissible.h): the segment from a
// gun's base to the gun may not enter one, and the gun keeps the clearance from it along its
// axis, as from the workpiece. They do not occlude the spray and take no coating: a fixture
// that shadows the part belongs in the workpiece mesh.
//
// A file is either JSON, {"boxes": [{"min": [x, y, z], "max": [x, y, z]}, …]} in mm, or a
// closed mesh in any format load_mesh reads, in the workpiece's units.

#include <memory>
#include <string>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

class SurfaceQuery;

class KeepOut {
 public:
  KeepOut();
  ~KeepOut();
  KeepOut(KeepOut&&) noexcept;
  KeepOut& operator=(KeepOut&&) noexcept;

  /// Error(kInput) naming the file for anything unreadable or invalid.
  static KeepOut load(const std::string& path, double unit_scale = 1.0);
  void add_box(const Eigen::AlignedBox3d& box);
  /// A closed mesh: inside is decided by the parity of crossings.
  void add_mesh(const Mesh& closed);

  bool empty() const { return boxes_.empty() && !query_; }
  Index boxes() const { return static_cast<Index>(boxes_.size()); }
  Index mesh_triangles() const;
  bool contains(const Eigen::Vector3d& p) const;
  /// The smallest t in [0, t_max] where origin + t·dir (unit) is inside a volume (0 when the
  /// origin is), or +infinity.
  double entry(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_max) const;

 private:
  std::vector<Eigen::AlignedBox3d> boxes_;
  std::unique_ptr<SurfaceQuery> query_;
};

}  // namespace sprayplan
