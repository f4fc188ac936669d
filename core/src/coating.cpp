#include "sprayplan/coating.h"

namespace sprayplan {

Eigen::VectorXd simulate_thickness(const DepositionModel& model, const Points& positions, const Points& normals,
                                   const GunState& guns, const PairSet& pairs) {
  return simulate_thickness(model, positions, normals, guns, transpose(pairs, static_cast<Index>(positions.rows())));
}

Eigen::VectorXd simulate_thickness(const DepositionModel& model, const Points& positions, const Points& normals,
                                   const GunState& guns, const PairsBySample& by_sample) {
  const Index m = static_cast<Index>(positions.rows());
  const Points g = guns.positions();
  const Points axes = -guns.direction;
  Eigen::VectorXd a = Eigen::VectorXd::Zero(m);
#pragma omp parallel for schedule(static)
  for (Index i = 0; i < m; ++i) {
    double sum = 0;
    for (std::int64_t k = by_sample.offsets[i]; k < by_sample.offsets[i + 1]; ++k) {
      const Index j = by_sample.gun[k];
      sum += model.influence(positions.row(i).data(), normals.row(i).data(), g.row(j).data(), axes.row(j).data()) *
             guns.time_s[j];
    }
    a[i] = model.flow_rate() * sum;
  }
  return a;
}

}  // namespace sprayplan
