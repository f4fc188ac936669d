#pragma once
// Splitting a mesh's long edges so that a per-vertex field can show what lies between the
// vertices: coating.ply and the report's pictures carry the thickness at the vertices of the
// workpiece refined to about the dense evaluation's spacing (a CAD export has few vertices on
// its flat faces: the ALSTOM part has 1,138 vertices for 9,199 samples).
//
// Each pass splits every edge longer than max_edge_mm at its midpoint, once, and re-triangulates
// each face by how many of its edges were split (1: two faces, 2: three, 3: four); edges are
// split once for both their faces, so the mesh stays conforming (no T-junctions). Passes repeat
// until no edge is too long, or until the next pass would exceed max_faces. The geometry does
// not change: every new vertex lies on an edge of the input.

#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

struct SubdivisionOptions {
  double max_edge_mm = 2.0;   // split edges longer than this, mm; > 0
  Index max_faces = 1000000;  // no pass that would produce more faces than this

  bool validate(std::string* error) const;
};

struct Subdivision {
  /// Vertices 0 .. #V−1 are the input's, in order; new ones follow. vertex_target_mm and
  /// vertex_mask are interpolated linearly along the split edges.
  Mesh mesh;
  std::vector<Index> face_parent;  // #F of mesh: the input face each face lies in
  int passes = 0;
  bool complete = true;  // false when max_faces stopped it with edges still too long
};

Subdivision subdivide_long_edges(const Mesh& mesh, const SubdivisionOptions& options);

}  // namespace sprayplan
