#pragma once
// Synthetic test panels: what a gauge would read on a flat plate sprayed with a known profile,
// computed with the planner's own deposition model (f of SPEC §2, pair by pair), not with the
// calibration's quadrature, plus Gaussian gauge noise.

#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include "sprayplan/calibration.h"
#include "sprayplan/deposition.h"

namespace sprayplan::test {

/// A model with H ∝ shape(θ/γ) (normalised by the model) and the default ζ.
inline DepositionModel model_with_profile(double gamma_deg, double flow, const std::function<double(double)>& shape) {
  const DepositionModel defaults;
  std::vector<double> h(512);
  for (size_t i = 0; i < h.size(); ++i) h[i] = shape(static_cast<double>(i) / (h.size() - 1));
  return DepositionModel(gamma_deg, flow, h, defaults.efficiency_zeta());
}

struct PanelSetup {
  double distance_mm = 40;
  double speed_mm_per_s = 200;  // stripe
  double time_s = 0.2;          // spot
  double spacing_mm = 0.1;      // between readings: a laser profilometer's scan
  double half_width_mm = 25;    // readings over [−w, w] (and the grid's square)
  double centre_mm = 0;         // where the gun's axis really was (the gauge's origin is 0)
  double noise_of_peak = 0.01;  // σ as a fraction of the largest noise-free reading
  std::uint32_t seed = 7;
};

/// Stripe or spot readings; `exact` (when given) receives the noise-free thickness.
inline PanelMeasurements synthetic_panel(const DepositionModel& model, PanelKind kind, bool grid, const PanelSetup& s,
                                         Eigen::VectorXd* exact = nullptr) {
  std::vector<double> across, along;
  const int n = static_cast<int>(std::lround(2 * s.half_width_mm / s.spacing_mm));
  if (kind == PanelKind::kSpot && !grid) {
    for (int i = 0; i <= n / 2; ++i) across.push_back(i * s.spacing_mm);
  } else if (grid) {
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j)
        across.push_back(-s.half_width_mm + i * s.spacing_mm), along.push_back(-s.half_width_mm + j * s.spacing_mm);
  } else {
    for (int i = 0; i <= n; ++i) across.push_back(-s.half_width_mm + i * s.spacing_mm);
  }
  const double a[3] = {0, 0, -1}, m[3] = {0, 0, 1};
  const double reach = s.distance_mm * model.tan_opening();
  const double step = 0.05;  // mm of traverse per simulated gun position
  PanelMeasurements r;
  r.kind = kind;
  r.across_mm = Eigen::Map<Eigen::VectorXd>(across.data(), static_cast<Index>(across.size()));
  if (grid) r.along_mm = Eigen::Map<Eigen::VectorXd>(along.data(), static_cast<Index>(along.size()));
  Eigen::VectorXd t(r.across_mm.size());
  for (Index i = 0; i < t.size(); ++i) {
    const double px = r.across_mm[i] - (kind == PanelKind::kSpot && !grid ? 0.0 : s.centre_mm);
    const double py = grid ? r.along_mm[i] - s.centre_mm : 0.0;
    double sum = 0;
    if (kind == PanelKind::kSpot) {
      const double p[3] = {px, py, 0}, g[3] = {0, 0, s.distance_mm};
      sum = model.flow_rate() * s.time_s * model.influence(p, m, g, a);
    } else {
      // The gun passes along x; the reading stands at x = 0, y = px.
      for (double x = -reach - step; x <= reach + step; x += step) {
        const double p[3] = {0, px, 0}, g[3] = {x, 0, s.distance_mm};
        sum += model.flow_rate() * (step / s.speed_mm_per_s) * model.influence(p, m, g, a);
      }
    }
    t[i] = sum;
  }
  if (exact) *exact = t;
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> noise(0.0, s.noise_of_peak * t.maxCoeff());
  for (Index i = 0; i < t.size(); ++i) t[i] += noise(rng);
  r.thickness_mm = t;
  return r;
}

/// max |H_fit − H_true| over the union of both cones, as a fraction of the true peak.
inline double profile_error_of_peak(const CalibrationResult& fit, const DepositionModel& truth) {
  const double kDeg = std::numbers::pi / 180;
  const double top = std::max(fit.opening_angle_deg, truth.opening_angle_deg());
  double peak = 0, worst = 0;
  for (double v : truth.profile_h_per_sr()) peak = std::max(peak, v);
  const DepositionModel fitted(fit.opening_angle_deg, fit.flow_rate_mm3_per_s, fit.h_per_sr, truth.efficiency_zeta());
  for (int i = 0; i <= 2000; ++i) {
    const double theta = top * i / 2000.0;
    const double hf = theta <= fit.opening_angle_deg ? fitted.profile(theta * kDeg) : 0.0;
    const double ht = theta <= truth.opening_angle_deg() ? truth.profile(theta * kDeg) : 0.0;
    worst = std::max(worst, std::abs(hf - ht));
  }
  return worst / peak;
}

}  // namespace sprayplan::test
