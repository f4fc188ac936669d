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
// - hat: a straight hat section like a B-pillar's (steep walls, small fillets), see below.
// - rib-lip: sheet parts close to each other: a plate with a thin rib and an overhanging lip,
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
//
// hat construction (x along the length, y across, z up): the section, from +y to −y: flange
// 40 mm – fillet – wall – fillet – top 80 mm – fillet – wall – fillet – flange 40 mm, extruded
// over x ∈ [-200, 200]. The flanges lie in z = 0, the top in z = H (wall_height_mm, default 60),
// centred on y = 0; both walls lean outwards by the draft δ (draft_deg, default 5°: near
// vertical) from the vertical. Widths and the height are measured to the sharp corners; all four
// fillets have radius r (fillet_radius_mm, default 6) and each turns by 90° − δ. The section is
// 80 + 80 + 2·H/cos δ + 4·(r·τ − 2·r·tan(τ/2)) long (τ = 90° − δ in rad): 272.1 mm and 0.109 m²
// at the defaults. Coated side: the outside of the hat (normals up on the top and flanges,
// outwards on the walls). Mesh: rows across the part (constant x) √3/2·h apart, offset as above;
// every straight piece and every fillet arc of a row gets its own even spacing of about h
// (edge_length_mm; at least two segments on a piece longer than 1.2·h, and no offset on a piece
// of fewer than three), so the fillets' tangent points are vertices and the fillet vertices lie
// on the arcs. One open surface, a single boundary loop.
//
// rib-lip construction (x, y in the plate, z up), three components that do not share vertices:
// - plate: [-150, 150] × [-100, 100] in z = 0, coated from above (normals +z), one open sheet.
// - rib: a thin wall standing on the plate, a 2 mm thick box over x ∈ [-120, 120],
//   y ∈ [-1, 1], z ∈ [0, H] (wall_height_mm, default 40) with its two walls, its top and its two
//   end faces but open at the bottom, where it stands on the plate; normals outwards.
// - lip: an overhanging shelf held free above the plate, a closed slab 2 mm thick over
//   x ∈ [-100, 100], y ∈ [10, 70] (60 mm deep, 9 mm from the rib), its underside at
//   z = L (lip_height_mm, default 25) and its top at L + 2; normals outwards: the top is coated
//   from above, the underside faces the plate.
// Area 60,000 + (2·240·H + 2·240 + 2·2·H) + (2·200·60 + 2·200·2 + 2·60·2) mm² (0.1049 m² at
// the defaults). Every planar face is meshed like the plane (edges about h; the 2 mm faces get
// one segment across while h ≥ 1.67 mm).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

enum class Shape {
  kPlane,
  kCylinder,
  kSphere,
  kSaddle,
  kInteriorCylinder,
  kInteriorSphere,
  kHill,
  kBpillar,
  kHat,
  kRibLip
};

/// Parses "plane", "cylinder", "sphere", "saddle", "interior-cylinder", "interior-sphere", "hill",
/// "bpillar", "hat", "rib-lip" (exactly these spellings); nullopt otherwise.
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
  /// hat: the wall height H; rib-lip: the rib's height. Unset: the shape's default (hat 60 mm,
  /// rib-lip 40 mm). Allowed: (0, 500] mm.
  std::optional<double> wall_height_mm;
  /// hat: the walls' draft from the vertical, degrees. Allowed: [0, 45].
  double draft_deg = 5;
  /// hat: the radius of all four fillets, mm. Allowed: > 0, and (validate(Shape, ...)) small
  /// enough that the fillets leave straight flanges, walls and top.
  double fillet_radius_mm = 6;
  /// rib-lip: the height of the lip's underside above the plate, mm. Allowed: [1, 500].
  double lip_height_mm = 25;

  /// True when every field is valid; otherwise false, and `error` (if not null) names the bad
  /// field and why.
  bool validate(std::string* error) const;
  /// validate(error), and the checks that depend on the shape (the hat's fillets must fit).
  bool validate(Shape shape, std::string* error) const;
};

/// The shape's mesh, placed as the header comment says. Expects options that validate(shape).
Mesh generate_shape(Shape shape, const ShapeOptions& options = {});

}  // namespace sprayplan
