#include "sprayplan/coating.h"

namespace sprayplan {

Eigen::VectorXd simulate_thickness(const DepositionModel& model, const Points& positions, const Points& normals,
                                   const GunState& guns, const PairSet& pairs) {
  return simulate_thickness(model, positions, normals, guns, transpose(pairs, static_cast<Index>(positions.rows())));
}

Eigen::VectorXd simulate_thickness(const DepositionModel& model, const Points& positions, const Points& normals,
                                   const GunState& guns, const PairsBySample& by_sample, FarDeposit* far) {
  const Index m = static_cast<Index>(positions.rows());
  const Points g = guns.positions();
  const Points axes = -guns.direction;
  Eigen::VectorXd a = Eigen::VectorXd::Zero(m);
  std::vector<std::int64_t> far_count(far ? static_cast<size_t>(m) : 0, 0);
  if (far) far->thickness_mm = Eigen::VectorXd::Zero(m);
  const double beyond2 = far ? far->beyond_mm * far->beyond_mm : 0;
#pragma omp parallel for schedule(static)
  for (Index i = 0; i < m; ++i) {
    double sum = 0, far_sum = 0;
    for (std::int64_t k = by_sample.offsets[i]; k < by_sample.offsets[i + 1]; ++k) {
      const Index j = by_sample.gun[k];
      const double deposit =
          model.influence(positions.row(i).data(), normals.row(i).data(), g.row(j).data(), axes.row(j).data()) *
          guns.time_s[j];
      sum += deposit;
      if (far && (positions.row(i) - g.row(j)).squaredNorm() > beyond2) {
        far_sum += deposit;
        ++far_count[static_cast<size_t>(i)];
      }
    }
    a[i] = model.flow_rate() * sum;
    if (far) far->thickness_mm[i] = model.flow_rate() * far_sum;
  }
  if (far) {
    far->pairs = 0;
    for (std::int64_t c : far_count) far->pairs += c;
  }
  return a;
}

}  // namespace sprayplan
