#pragma once
// Masked surface (docs/calibration.md, "Masks and keep-out volumes"): regions that must stay
// bare, as a per-vertex PLY property `mask` (1 masked, 0 coated; welded copies take the
// largest) or as a second mesh of the bare regions. A sample is masked where the interpolated
// vertex mask is at least 0.5; its target is 0 and the objective weighs its deposit against the
// mask tolerance (objective.h). No gun stands on masked surface.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/mesh.h"
#include "sprayplan/sampling.h"

namespace sprayplan {

struct GunLevel;

struct MaskOptions {
  /// Most deposit a masked sample may take (µm): the scale its deposit is judged on.
  double tolerance_um = 10;
  /// A second mesh of the bare regions (any format load_mesh reads, same units and placement
  /// as the workpiece); empty: the workpiece's own `mask` property, if any.
  std::string mesh_path;
  /// A workpiece vertex within this distance of the mask mesh is masked (mm).
  double mesh_distance_mm = 0.5;

  bool validate(std::string* error) const;
};

/// Sets mesh.vertex_mask: 1 for the vertices within distance_mm of `mask`, 0 elsewhere.
void mask_from_mesh(Mesh& mesh, const Mesh& mask, double distance_mm);

/// 1 for the points where the interpolated vertex mask is ≥ 0.5 (all 0 without a mask).
std::vector<std::uint8_t> masked_points(const Mesh& mesh, const SurfacePoints& points);

/// The mesh edges between a masked and an unmasked vertex: the mask's rim (for edge_distance).
std::vector<std::array<Index, 2>> mask_rim_edges(const Mesh& mesh, const MeshTopology& topology);

/// The guns of `level` whose base is not on masked surface (ascending; strip guns go with the
/// boundary face they continue), for GunLevel::select.
std::vector<Index> guns_off_mask(const Mesh& mesh, const GunLevel& level);

}  // namespace sprayplan
