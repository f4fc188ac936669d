#pragma once
// Procedural workpieces for `sprayplan generate SHAPE -o FILE` (SPEC §7): the test and benchmark
// parts, with the default dimensions SPEC §7 fixes. All lengths in mm.
//
// Placement (x, y, z in mm):
// - plane: the square [-100, 100] × [-100, 100] in z = 0; normals +z.
// - cylinder: the surface at radius 100 from the y axis, y ∈ [-100, 100], a 120° arc centred on
//   +z (polar angle φ ∈ [-60°, 60°] from +z towards +x; the apex line is x = 0, z = 100); coated
//   on the convex side, normals point away from the axis.
// - sphere: the cap of the sphere of radius 100 centred at the origin with its apex at
//   (0, 0, 100) and a half-angle of 60° (z ≥ 50, rim radius 86.6); coated on the convex side,
//   normals point away from the centre.
// - saddle: z = (x² − y²)/300 over [-100, 100] × [-100, 100] (z ∈ [-33.3, 33.3]); normals have
//   a +z component.
// - interior-cylinder, interior-sphere: the same surfaces with reversed winding, coated on the
//   concave side (normals point towards the axis, the centre).
// - hill: the plane with per-vertex target S(r) = T·(1 + 0.25·(1 + cos(π·r/60))) for r < 60,
//   T elsewhere, r = hypot(x, y) (the paper's §6 Fig. 5): 1.5·T at the centre.
// - bpillar: a car B-pillar mould like the paper's §6 workpiece (48,064 triangles, ~0.32 m²),
//   see below.
// Only hill fills Mesh::vertex_target_mm; every other shape leaves it empty.
//
// Meshing: every surface is a stack of rows of points joined pairwise by triangle strips, each
// strip taking the shorter diagonal at every step. Consecutive rows are offset by half a point
// spacing and spaced √3/2 of it apart, so the triangles are near-equilateral with edges of about
// edge_length_mm (right triangles with a half edge where an offset row meets the boundary). The
// rows follow arc length (the saddle's in x and y separately), so the spacing holds on the
// curved shapes too; the saddle's x and y lines cross at up to 18° off square near its corners,
// which stretches some edges to 1.13·edge_length_mm. The sphere cap is a disc of concentric rings
// at even geodesic steps from the apex, each with as many points as its circumference takes: no
// polar slivers; where neighbouring rings' points line up the triangles are right-angled (edges up
// to 1.35·edge_length_mm, angles ≥ 40°). Every mesh is one connected open surface with a single
// boundary loop, no duplicate vertices, and counter-clockwise winding seen from the coated side.
//
// bpillar construction (x along the length, y across, z up):
// - Spine: a circular arc of radius 3000 mm and length 1200 mm in the x-z plane, through the
//   origin with its tangent along +x there, bowing up: its ends lie 60 mm lower, at x = ±596. The
//   section plane at arc length t ∈ [-600, 600] is spanned by +y and the spine's outward normal
//   ("up", +z at the origin).
// - Section (y, up), from +y to −y: flange 30 mm – fillet r 10 – wall with a 15° draft – fillet
//   r 12 – top – fillet r 12 – wall with a 25° draft – fillet r 10 – flange 30 mm, the flanges in
//   the spine's plane (up = 0). Flange widths, wall heights and drafts are measured to the sharp
//   corners the fillets round off; the fillets keep the surface smooth at the 4–5 mm sample
//   spacing.
// - Along the length, with u = t/1200 + 1/2 ∈ [0, 1] (the narrow end at −x): top width
//   60 + 50·(3u² − 2u³) mm (60 → 110), height 42 + 36·(1 − cos(π·u))/2 mm (42 → 78). The section
//   is 151 mm wide across the flanges at −x and 227 mm at +x.
// - Bounding box about [-604, 612] × [-121, 106] × [-60, 63] mm; area 0.322 m² (the paper's part:
//   about 0.32 m²).
// - Coated side: the outside of the hat (normals up on the top and the flanges, outwards on the
//   walls: every normal has a +z component).
// - Mesh: rows across the part at even arc-length steps along the spine, points at even
//   arc-length steps along each row's section, offset rows as above, with one spacing chosen so
//   that the count comes within 1 % of bpillar_triangles (3.9 mm edges at 48,000). Deterministic.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

enum class Shape { kPlane, kCylinder, kSphere, kSaddle, kInteriorCylinder, kInteriorSphere, kHill, kBpillar };

/// Parses "plane", "cylinder", "sphere", "saddle", "interior-cylinder", "interior-sphere", "hill",
/// "bpillar" (exactly these spellings); nullopt otherwise.
std::optional<Shape> parse_shape(std::string_view name);
/// The name parse_shape accepts for the shape.
std::string_view shape_name(Shape shape);
/// Every shape's name, in the enum's order (for help texts).
std::vector<std::string_view> shape_names();

struct ShapeOptions {
  /// Target triangle edge length of the basic shapes (all but bpillar), mm; SPEC §7: about 2.5.
  /// Allowed: [0.1, 50].
  double edge_length_mm = 2.5;
  /// T of the hill target, mm (SPEC §7); the hill's vertex_target_mm is T beyond r = 60 mm. > 0.
  double target_mm = 1.0;
  /// Approximate triangle count of the bpillar (met within 1 %). Allowed: [1000, 10,000,000].
  int bpillar_triangles = 48000;

  /// True when every field is valid; otherwise false, and `error` (if not null) names the bad
  /// field and why.
  bool validate(std::string* error) const;
};

/// The shape's mesh, placed as the header comment says. Expects options that validate().
Mesh generate_shape(Shape shape, const ShapeOptions& options = {});

}  // namespace sprayplan
