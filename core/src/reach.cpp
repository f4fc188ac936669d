#include "sprayplan/reach.h"

#include <algorithm>

namespace sprayplan {

double nominal_influence(const DepositionModel& model, double distance_mm) {
  const double s[3] = {0, 0, 0}, m[3] = {0, 0, 1}, g[3] = {0, 0, distance_mm}, a[3] = {0, 0, -1};
  return model.influence(s, m, g, a);
}

std::vector<std::uint8_t> reachable_samples(const DepositionModel& model, const Points& sp, const Points& sn,
                                            const Points& base, const Points& dir, const Eigen::VectorXd& lo_mm,
                                            const Eigen::VectorXd& hi_mm, double d_min, double d_max,
                                            const PairSet& pairs, double min_influence,
                                            const Eigen::VectorXd* distance_mm, int steps) {
  const Index m = static_cast<Index>(sp.rows());
  if (!(min_influence > 0)) {
    std::vector<std::uint8_t> reach(static_cast<size_t>(m), 0);
    for (Index i : pairs.samples) reach[static_cast<size_t>(i)] = 1;
    return reach;
  }
  return reachable_samples(model, sp, sn, base, dir, lo_mm, hi_mm, d_min, d_max, transpose(pairs, m), min_influence,
                           distance_mm, steps);
}

std::vector<std::uint8_t> reachable_samples(const DepositionModel& model, const Points& sp, const Points& sn,
                                            const Points& base, const Points& dir, const Eigen::VectorXd& lo_mm,
                                            const Eigen::VectorXd& hi_mm, double d_min, double d_max,
                                            const PairsBySample& by, double min_influence,
                                            const Eigen::VectorXd* distance_mm, int steps) {
  const Index m = static_cast<Index>(sp.rows());
  std::vector<std::uint8_t> reach(static_cast<size_t>(m), 0);
  if (!(min_influence > 0)) {
    for (Index i = 0; i < m; ++i) reach[static_cast<size_t>(i)] = by.offsets[i + 1] > by.offsets[i];
    return reach;
  }
  steps = std::max(steps, 2);
#pragma omp parallel for schedule(dynamic, 256)
  for (Index i = 0; i < m; ++i) {
    const Eigen::RowVector3d si = sp.row(i), mi = sn.row(i);
    const double ss[3] = {si[0], si[1], si[2]}, ms[3] = {mi[0], mi[1], mi[2]};
    // Most samples are reached at their first pair: stop there.
    for (std::int64_t k = by.offsets[i]; k < by.offsets[i + 1] && !reach[static_cast<size_t>(i)]; ++k) {
      const Index j = by.gun[k];
      const double lo = lo_mm.size() > j ? lo_mm[j] : d_min, hi = hi_mm.size() > j ? hi_mm[j] : d_max;
      const Eigen::RowVector3d b = base.row(j), n = dir.row(j), a = -n;
      for (int q = distance_mm ? -1 : 0; q < steps; ++q) {
        const double d = q < 0 ? (*distance_mm)[j] : lo + (hi - lo) * q / (steps - 1);
        const Eigen::RowVector3d g = b + d * n;
        const double gs[3] = {g[0], g[1], g[2]}, as[3] = {a[0], a[1], a[2]};
        if (model.influence(ss, ms, gs, as) >= min_influence) {
          reach[static_cast<size_t>(i)] = 1;
          break;
        }
      }
    }
  }
  return reach;
}

}  // namespace sprayplan
