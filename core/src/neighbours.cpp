#include "sprayplan/neighbours.h"

#include <algorithm>
#include <cmath>
#include <nanoflann.hpp>
#include <numbers>

namespace sprayplan {

namespace {

struct Cloud {
  const Points& p;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(p.rows()); }
  double kdtree_get_pt(size_t i, size_t d) const { return p(static_cast<Index>(i), static_cast<Index>(d)); }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3, std::uint32_t>;

// directions (optional): keep only candidates whose direction has a dot product >= min_cos with
// the query's (points and queries are the same set then).
Neighbourhood build(const Points& points, const Points& queries, int k, bool exclude_self,
                    const Points* directions = nullptr, double min_cos = -2) {
  Neighbourhood nb;
  nb.k = k;
  const Index nq = static_cast<Index>(queries.rows());
  nb.index.assign(static_cast<size_t>(nq) * k, -1);
  nb.weight.assign(static_cast<size_t>(nq) * k, 0.0);
  if (points.rows() == 0 || nq == 0) return nb;
  Cloud cloud{points};
  Tree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  // A few spare candidates, so that ties at the k-th distance are broken by index.
  // With a direction filter, more: across a crease the nearest half may all be rejected.
  const size_t extra = directions ? 3 * static_cast<size_t>(k) + 1 : 0;
  const size_t want =
      std::min<size_t>(static_cast<size_t>(k) + (exclude_self ? 1 : 0) + 3 + extra, static_cast<size_t>(points.rows()));
  // Per-point gaps summed in order afterwards: the same gap_mean for any thread count.
  std::vector<double> gaps(static_cast<size_t>(nq), 0.0);
#pragma omp parallel for schedule(static)
  for (Index j = 0; j < nq; ++j) {
    std::vector<std::uint32_t> idx(want);
    std::vector<double> d2(want);
    const double q[3] = {queries(j, 0), queries(j, 1), queries(j, 2)};
    const size_t found = tree.knnSearch(q, want, idx.data(), d2.data());
    std::vector<std::pair<double, Index>> c;
    c.reserve(found);
    for (size_t r = 0; r < found; ++r) {
      const Index i = static_cast<Index>(idx[r]);
      if (exclude_self && i == j) continue;
      if (directions && directions->row(i).dot(directions->row(j)) < min_cos) continue;
      // Exact distances (nanoflann's are the same, but recomputing keeps ties exact).
      c.emplace_back((points.row(i) - queries.row(j)).squaredNorm(), i);
    }
    std::sort(c.begin(), c.end());
    const size_t use = std::min<size_t>(static_cast<size_t>(k), c.size());
    const size_t row = static_cast<size_t>(j) * k;
    // Coincident points take all the weight, shared equally (Shepard's limit).
    size_t zeros = 0;
    for (size_t q2 = 0; q2 < use; ++q2) zeros += c[q2].first == 0 ? 1 : 0;
    double wsum = 0, gap = 0;
    for (size_t q2 = 0; q2 < use; ++q2) {
      nb.index[row + q2] = c[q2].second;
      const double w = zeros ? (c[q2].first == 0 ? 1.0 : 0.0) : 1.0 / c[q2].first;
      nb.weight[row + q2] = w;
      wsum += w;
      gap += std::sqrt(c[q2].first);
    }
    for (size_t q2 = 0; q2 < use; ++q2) nb.weight[row + q2] /= wsum;
    gaps[j] = use ? gap / static_cast<double>(use) : 0.0;
  }
  // Over the points that have neighbours: an empty row (direction filter) has no gap.
  double gap_sum = 0;
  Index rows = 0;
  for (Index j = 0; j < nq; ++j)
    if (nb.index[static_cast<size_t>(j) * k] >= 0) {
      gap_sum += gaps[static_cast<size_t>(j)];
      ++rows;
    }
  nb.gap_mean = rows ? gap_sum / static_cast<double>(rows) : 0.0;
  return nb;
}

}  // namespace

Neighbourhood nearest_others(const Points& points, int k) { return build(points, points, k, true); }

Neighbourhood nearest_of(const Points& points, const Points& queries, int k) {
  return build(points, queries, k, false);
}

Neighbourhood nearest_others_alike(const Points& points, const Points& directions, double max_angle_deg, int k) {
  if (max_angle_deg >= 180) return build(points, points, k, true);
  return build(points, points, k, true, &directions, std::cos(max_angle_deg * std::numbers::pi / 180));
}

}  // namespace sprayplan
