#pragma once
// Gun base points and directions (SPEC §1, paper §4, §6).
//
// Guns stand on base points b_j spread evenly (Turk) over the workpiece and, by default, over a
// virtual strip of width R beyond every boundary edge (the paper's "virtually extend the surface
// at the boundary"). The strip continues each boundary face in its own plane, outward and
// perpendicular to the edge, with round joins at convex corners and mitred joins at concave
// ones; it holds no samples and occludes nothing. A gun looks along -n_j, where n_j is the
// barycentric interpolation of smoothed vertex vectors (mean of the incident face normals, then
// `smoothing` rounds of averaging over the adjacent vertices).

#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/admissible.h"
#include "sprayplan/mesh.h"
#include "sprayplan/sampling.h"

namespace sprayplan {

/// The surface gun base points live on: the workpiece's faces first (same indices), then the
/// strip's faces. Strip vertices carry the vector of the boundary vertex they grew from.
struct GunSurface {
  Mesh mesh;
  MeshTopology topology;
  Index workpiece_faces = 0;  // faces [0, workpiece_faces) belong to the workpiece
  Points vertex_directions;   // #V × 3 unit vectors (smoothed across everything)
  /// #F·3 × 3: the direction at corner k of face f (row 3f + k), smoothed only within the
  /// corner's side of any crease. n_j interpolates these.
  Points corner_directions;
  Index crease_edges = 0;
  double strip_width_mm = 0;
  /// For every face, the workpiece face it is or continues (a strip face: its boundary face).
  std::vector<Index> source_face;

  double strip_area_mm2() const;
};

/// Vertex vectors of SPEC §1: mean of the incident face normals, then `iterations` rounds of
/// replacing every vector by the renormalised mean of its adjacent vertices' vectors.
Points smoothed_vertex_directions(const Mesh& mesh, const MeshTopology& topology, int iterations);

/// strip_width_mm = 0 gives the workpiece alone. Directions are not smoothed across convex
/// edges sharper than crease_angle_deg (180: smoothed across everything, the paper's rule), so
/// a gun near a CAD part's outer edge aims at its own face instead of across the edge.
/// With strips_at_creases the surface is first cut open along its convex creases, so each face
/// side of a crease gets a strip beyond it like a boundary (and its own directions); the faces
/// keep their indices, the vertices do not.
GunSurface build_gun_surface(const Mesh& mesh, const MeshTopology& topology, double strip_width_mm,
                             int smoothing_iterations = 5, double crease_angle_deg = 180,
                             bool strips_at_creases = false);

struct GunLevel {
  double spacing_mm = 0;
  Points base;                         // #N × 3 base points b_j, mm
  Points direction;                    // #N × 3 unit n_j, surface -> gun
  std::vector<std::uint8_t> on_strip;  // #N, 1 where b_j lies on the virtual strip
  std::vector<Index> workpiece_face;   // #N, the workpiece face b_j lies on or continues
  /// Each gun's admissible distance interval (SPEC §2); empty: [d_min, d_max] for all.
  DistanceIntervals interval;
  TurkSummary turk;

  Index size() const { return static_cast<Index>(base.rows()); }
  /// The guns `keep` (ascending indices), in that order.
  GunLevel select(const std::vector<Index>& keep) const;
};

struct GunLayoutOptions {
  double finest_spacing_mm = 4.7;  // SPEC §1 default (the paper's B-pillar density)
  int levels = 3;                  // hierarchy levels; each coarser one has spacing × √2
  std::uint64_t seed = 1;
  TurkOptions turk;          // spacing and seed are set per level
  bool finest_only = false;  // leave the coarser levels empty (no hierarchy to solve)

  bool validate(std::string* error) const;
  /// Spacing of level l, l = 0 the coarsest, levels − 1 the finest.
  double spacing(int level) const;
};

/// Generates every level independently (its own Turk run and seed), ordered coarsest first;
/// with finest_only, the coarser entries stay empty.
std::vector<GunLevel> make_gun_levels(const GunSurface& surface, const GunLayoutOptions& options);

/// Appends guns along the convex creases (edges sharper than angle_deg whose surface turns away
/// from its normals), one per level.spacing_mm of edge, each aimed along the bisector of its
/// two faces' normals: an edge then gets a gun that sprays both faces at the same impact, as a
/// coating engineer's edge pass does. Returns how many were added.
Index add_crease_guns(const Mesh& mesh, const MeshTopology& topology, double angle_deg, GunLevel& level);

/// n_j for points on the gun surface (barycentric interpolation, renormalised).
Points interpolate_directions(const GunSurface& surface, const SurfacePoints& points);

}  // namespace sprayplan
