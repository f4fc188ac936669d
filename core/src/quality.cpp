#include "sprayplan/quality.h"

#include <algorithm>
#include <cmath>

namespace sprayplan {

ToleranceBand tolerance_band(const Eigen::VectorXd& a, const Eigen::VectorXd& s,
                             const std::vector<std::uint8_t>& counted, double tolerance_pct, double area_per_point) {
  ToleranceBand b;
  b.tolerance_pct = tolerance_pct;
  const double p = tolerance_pct / 100;
  Index inside = 0, above = 0, below = 0;
  for (Index i = 0; i < a.size(); ++i) {
    if (!counted[static_cast<size_t>(i)]) continue;
    if (a[i] > (1 + p) * s[i])
      ++above;
    else if (a[i] < (1 - p) * s[i])
      ++below;
    else
      ++inside;
  }
  b.points = inside + above + below;
  b.area_mm2 = b.points * area_per_point;
  if (b.points > 0) {
    const double n = static_cast<double>(b.points);
    b.inside = inside / n, b.above = above / n, b.below = below / n;
  }
  return b;
}

MaskDeposit mask_deposit(const Eigen::VectorXd& a, const std::vector<std::uint8_t>& masked, double tolerance_um,
                         double area_per_point) {
  MaskDeposit m;
  m.tolerance_um = tolerance_um;
  std::vector<double> um;
  for (Index i = 0; i < a.size(); ++i)
    if (static_cast<size_t>(i) < masked.size() && masked[static_cast<size_t>(i)]) um.push_back(1e3 * a[i]);
  m.points = static_cast<Index>(um.size());
  m.area_mm2 = m.points * area_per_point;
  if (um.empty()) return m;
  double sum = 0;
  Index above = 0;
  for (double v : um) sum += v, above += v > tolerance_um;
  m.mean_um = sum / static_cast<double>(um.size());
  m.volume_mm3 = 1e-3 * sum * area_per_point;
  m.above_tolerance = static_cast<double>(above) / static_cast<double>(um.size());
  std::sort(um.begin(), um.end());
  m.max_um = um.back();
  // Nearest rank, as the error statistics (statistics.h) take it.
  m.p95_um = um[std::min(um.size() - 1, static_cast<size_t>(std::ceil(0.95 * static_cast<double>(um.size()))) - 1)];
  return m;
}

}  // namespace sprayplan
