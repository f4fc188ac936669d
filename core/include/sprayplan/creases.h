#pragma once
// Sharp features: edges where the surface turns by more than a threshold between its two faces
// (a CAD part's edges, a sheet's bends). Gun directions are not smoothed across them (guns.h),
// and the statistics are also given without a band around them (statistics.h).

#include <array>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

/// The interior manifold edges (as vertex pairs) whose face normals differ by more than
/// `angle_deg`. 180 or more: none.
std::vector<std::array<Index, 2>> crease_edges(const Mesh& mesh, const MeshTopology& topology, double angle_deg);

/// For every face corner (3·f + k) the id of its smoothing group: corners of one vertex share
/// a group when their faces are joined around the vertex through edges that are not convex
/// creases (a concave crease joins: smoothing across it tilts guns away from the other wall).
/// Groups are numbered 0..count−1.
std::vector<Index> corner_groups(const Mesh& mesh, const MeshTopology& topology, double angle_deg, Index* count);

}  // namespace sprayplan
