#include "sprayplan/recompute.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sprayplan/stopwatch.h"
#include "sprayplan/surface_query.h"

namespace sprayplan {

namespace {

double table(const std::vector<double>& x, const std::vector<double>& y, double v) {
  if (v <= x.front()) return y.front();
  if (v >= x.back()) return y.back();
  const size_t k = static_cast<size_t>(std::upper_bound(x.begin(), x.end(), v) - x.begin());
  const double w = (v - x[k - 1]) / (x[k] - x[k - 1]);
  return (1 - w) * y[k - 1] + w * y[k];
}

}  // namespace

RecomputeSummary recompute_check(const SurfaceQuery& query, const DepositionModel& model, const GunState& guns,
                                 const Points& pos, const Points& nrm, const Eigen::VectorXd& target,
                                 const Eigen::VectorXd& thickness, const RecomputeOptions& o) {
  const auto t0 = Clock::now();
  RecomputeSummary s;
  const Index m = static_cast<Index>(pos.rows());
  if (m == 0 || guns.size() == 0) return s;
  const Index count = std::min(o.points, m);
  const std::vector<double> th = model.profile_theta_deg(), imp = model.efficiency_impact_deg();
  const std::vector<double>& h = model.profile_h_per_sr();
  const std::vector<double>& zeta = model.efficiency_zeta();
  const double gamma = model.opening_angle_deg();
  const Points g = guns.positions();
  std::vector<double> diff(static_cast<size_t>(count));
  // Masked samples (target 0) are measured against the mean coated target instead.
  double positive = 0;
  Index coated = 0;
  for (Index i = 0; i < m; ++i)
    if (target[i] > 0) positive += target[i], ++coated;
  const double reference = coated > 0 ? positive / coated : 1.0;
#pragma omp parallel for schedule(dynamic, 4)
  for (Index q = 0; q < count; ++q) {
    const Index i = static_cast<Index>((static_cast<std::int64_t>(q) * m) / count);
    const Eigen::Vector3d si = pos.row(i).transpose(), mi = nrm.row(i).transpose();
    double a = 0;
    for (Index j = 0; j < guns.size(); ++j) {
      const Eigen::Vector3d r = si - g.row(j).transpose();
      const double len = r.norm();
      if (!(len > 0)) continue;
      const Eigen::Vector3d axis = -guns.direction.row(j).transpose();
      const double theta = std::acos(std::clamp(r.dot(axis) / len, -1.0, 1.0)) * 180 / std::numbers::pi;
      const double cos_imp = -r.dot(mi) / len;
      if (theta > gamma || cos_imp <= 0) continue;
      if (len > o.hit_tolerance_mm &&
          query.first_hit(g.row(j).transpose(), r / len, 0, len - o.hit_tolerance_mm) < len - o.hit_tolerance_mm)
        continue;
      const double impact = std::acos(std::min(1.0, cos_imp)) * 180 / std::numbers::pi;
      a += guns.time_s[j] * cos_imp * table(th, h, theta) * table(imp, zeta, impact) / (len * len);
    }
    a *= model.flow_rate();
    diff[static_cast<size_t>(q)] = std::abs(a - thickness[i]) / (target[i] > 0 ? target[i] : reference);
  }
  s.points = count;
  for (Index q = 0; q < count; ++q)
    if (diff[q] > s.max_abs_diff_over_target) {
      s.max_abs_diff_over_target = diff[q];
      s.worst_point = static_cast<Index>((static_cast<std::int64_t>(q) * m) / count);
    }
  s.seconds = seconds_since(t0);
  return s;
}

}  // namespace sprayplan
