#pragma once
// Which side of a workpiece is coated (SPEC §1): the side its face normals point to. Meshes
// from CAD exports and scanners often have inconsistent or inward winding; a user should not
// have to know. Per connected component (faces joined by manifold edges):
// - the winding is made consistent across the component (breadth-first across its edges);
// - a closed component (every edge shared by exactly two of its faces) is turned so that its
//   normals point out of the material: a ray from a face along its normal crosses the closed
//   components an even number of times exactly when it leaves the material. This also holds
//   for the shell of an internal cavity, whose coated side faces into the cavity;
// - an open sheet keeps the side most of its area already faced (its winding is the only
//   statement of which side is meant).
// `--flip` applies after this and coats the other side of everything.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

struct OrientationReport {
  Index components = 0;
  Index closed_components = 0;
  Index flipped_faces = 0;         // faces whose winding was reversed
  Index turned_components = 0;     // closed components turned outward as a whole
  Index non_orientable_edges = 0;  // edges where consistency could not be reached (Möbius-like)
  /// Reversed faces as [begin, end) runs of face indices (the mesh's face order after loading).
  std::vector<std::pair<Index, Index>> flipped_face_runs;
};

/// Orients `mesh` in place as described above.
OrientationReport orient_outward(Mesh& mesh);

/// Component id of every face (faces joined by edges that exactly two faces share).
std::vector<Index> face_components(const Mesh& mesh, const MeshTopology& topology, Index* count = nullptr);

}  // namespace sprayplan
