#pragma once
// Error statistics of SPEC §5: e_i = (A_i − S_i)/S_i; mean |e|, max |e| and the 95th percentile
// of |e| (nearest rank), as fractions, over all points and over the interior ones (farther from
// the mesh boundary than the footprint radius R).

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

struct ErrorStats {
  double mean_abs_rel_error = 0;
  double max_abs_rel_error = 0;
  double p95_abs_rel_error = 0;
  Index count = 0;
};

/// Relative errors (A − S)/S; 0 where S = 0 (masked surface, judged by its deposit instead and
/// kept out of every error statistic by the callers).
Eigen::VectorXd relative_errors(const Eigen::VectorXd& thickness, const Eigen::VectorXd& target);

/// Over the points with mask[i] != 0 (all points when mask is empty).
ErrorStats error_stats(const Eigen::VectorXd& rel_error, const std::vector<std::uint8_t>& mask = {});

/// Euclidean distance (mm) from each point to the nearest boundary edge of the mesh, or +inf
/// where that is more than `cap_mm` (always on a closed mesh). Spatial hashes over probes
/// along the boundary edges keep it near O(points + boundary edges) for a cap of a few
/// footprint radii.
Eigen::VectorXd boundary_distance(const Mesh& mesh, const MeshTopology& topology, const Points& points,
                                  double cap_mm = std::numeric_limits<double>::infinity());

/// The same for any set of mesh edges (vertex pairs), e.g. the creases.
Eigen::VectorXd edge_distance(const Mesh& mesh, const std::vector<std::array<Index, 2>>& edges, const Points& points,
                              double cap_mm = std::numeric_limits<double>::infinity());

/// 1 where a point of another owner lies within `radius_mm`: the band along the borders
/// between patches where seams would show. Spatial hash, O(points).
std::vector<std::uint8_t> near_other_owner(const Points& points, const std::vector<Index>& owner, double radius_mm);

/// 1 where boundary_distance > radius.
std::vector<std::uint8_t> interior_mask(const Eigen::VectorXd& boundary_distance, double radius_mm);

}  // namespace sprayplan
