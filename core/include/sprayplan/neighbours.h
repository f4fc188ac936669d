#pragma once
// k-nearest-neighbour sets with Shepard's inverse-square weights (SPEC §3, paper §5.2), used for
// the smoothness terms (the k nearest other guns of a level) and for the transfer between
// hierarchy levels (the k nearest coarse base points of a fine gun).

#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

/// Rows of k neighbours: index[j*k + q] and weight[j*k + q], q = 0..k-1, nearest first, ties
/// broken by the lower index; weights |b_q − x_j|⁻² normalised to sum 1. A row may hold fewer
/// than k valid entries only when there are fewer than k points (then index −1, weight 0).
struct Neighbourhood {
  int k = 6;
  std::vector<Index> index;
  std::vector<double> weight;
  /// Mean over the query points of the mean distance to their neighbours (gap_mean, mm).
  double gap_mean = 0;

  Index size() const { return k > 0 ? static_cast<Index>(index.size() / static_cast<size_t>(k)) : 0; }
};

/// The k nearest *other* points of each point (the smoothness neighbourhoods N_j).
Neighbourhood nearest_others(const Points& points, int k = 6);

/// The same, but a point only takes neighbours whose unit direction is within max_angle_deg of
/// its own (the smoothness neighbourhoods that stop at creases). A point with no such neighbour
/// among its nearest 4k + 4 has an empty row (all index −1).
Neighbourhood nearest_others_alike(const Points& points, const Points& directions, double max_angle_deg, int k = 6);

/// For each query point, the k nearest of `points` (the hierarchy transfer).
Neighbourhood nearest_of(const Points& points, const Points& queries, int k = 6);

}  // namespace sprayplan
