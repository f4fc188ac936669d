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
  /// Spacing of the masked samples on the mask's rim (mask_rim_points), as a fraction of the
  /// sample spacing; 0: no rim row. The objective sees only its samples, and the Turk set's
  /// nearest masked sample can stand a whole spacing inside the rim, where the coated side's
  /// ramp has long decayed: on the door skin the dense set found 209 µm (10 τ) at the rim while
  /// every sample held 9.7 µm. A row on the rim itself holds the deposit where it is largest.
  double rim_spacing = 0.25;

  bool validate(std::string* error) const;
};

/// Sets mesh.vertex_mask: 1 for the vertices within distance_mm of `mask`, 0 elsewhere.
void mask_from_mesh(Mesh& mesh, const Mesh& mask, double distance_mm);

/// 1 for the points where the interpolated vertex mask is ≥ 0.5 (all 0 without a mask).
std::vector<std::uint8_t> masked_points(const Mesh& mesh, const SurfacePoints& points);

/// The mesh edges between a masked and an unmasked vertex: the mask's rim (for edge_distance).
std::vector<std::array<Index, 2>> mask_rim_edges(const Mesh& mesh, const MeshTopology& topology);

/// Points on the mask's rim as masked_points draws it (the 0.5 isoline of the interpolated
/// vertex mask: in each face with masked and unmasked corners, the segment between its two
/// crossed edges), the midpoints of pieces at most `spacing_mm` long, all masked by
/// masked_points (the isoline taken at 0.5 + 1e-6, a few nanometres on the masked side of a
/// millimetre edge). A point closer than half a spacing to an earlier one is left out, so that a
/// mesh much finer than the spacing adds no more than the rim's length needs (gaps then stay
/// under 1.5 spacings). O(faces + points), in face order: deterministic.
SurfacePoints mask_rim_points(const Mesh& mesh, double spacing_mm);

/// The guns of `level` whose base is not on masked surface (ascending; strip guns go with the
/// boundary face they continue), for GunLevel::select.
std::vector<Index> guns_off_mask(const Mesh& mesh, const GunLevel& level);

}  // namespace sprayplan
