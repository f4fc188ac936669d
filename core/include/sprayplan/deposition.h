#pragma once
// The deposition model of SPEC §2 (paper §5.1, after Duncan et al.): a gun at g spraying along
// the axis a for t seconds puts Q·t·f on a surface point s with normal m, where
//   f = v · cos θ_imp · H(θ) · ζ(θ_imp) / |r|²   (1/mm²),  r = s − g,
//   θ = angle(r, a), cos θ_imp = −(r·m)/|r|.
// H (1/sr) and ζ are lookup tables with linear interpolation, as the paper has it, so measured
// profiles plug in unchanged: H at K ≥ 256 evenly spaced θ in [0, γ], renormalised so that
// 2π ∫₀^γ H(θ) sin θ dθ = 1 exactly for the interpolated table (then a gun puts Q·t mm³ into its
// cone), and ζ at 1° steps from 0° to 90°.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace sprayplan {

struct DepositionOptions {
  double opening_angle_deg = 18.33;  // γ, the cone's half-angle (paper §6)
  double flow_rate_mm3_per_s = 56;   // Q (paper §6)
  int profile_samples = 512;         // K, table entries of H over [0, γ]
  /// Optional CSV files, two columns each: `theta_deg,h` (any positive scale; renormalised) and
  /// `impact_deg,zeta` (ζ in [0, 1]). Resampled onto the model's grids by linear interpolation;
  /// H is zero beyond the file's last angle, ζ is held at its end values.
  std::string profile_csv;
  std::string efficiency_csv;
  /// Where Q came from, for report.json: "default", "--flow-rate", "process settings" or
  /// "calibration FILE".
  std::string flow_source = "default";

  bool validate(std::string* error) const;
};

class DepositionModel {
 public:
  /// The defaults of SPEC §2: H ∝ (1 − (θ/γ)²)² and ζ through (0°, 1), (30°, 1), (60°, 0.6), (90°, 0).
  /// Throws Error(kInput) when a CSV table cannot be read or is invalid.
  explicit DepositionModel(const DepositionOptions& options = {});
  /// From tables as report.json holds them (H at evenly spaced θ over [0, γ], renormalised
  /// again; ζ at 1° over [0°, 90°]): how a worker rebuilds the coordinator's model.
  /// Error(kInput) when a table has the wrong size or values.
  DepositionModel(double opening_angle_deg, double flow_rate_mm3_per_s, std::vector<double> h_per_sr,
                  std::vector<double> zeta);

  double opening_angle_deg() const { return gamma_deg_; }
  double cos_opening() const { return cos_gamma_; }
  double tan_opening() const { return std::tan(gamma_rad_); }
  double flow_rate() const { return flow_; }

  /// The tables as used (after resampling and renormalisation), for report.json.
  std::vector<double> profile_theta_deg() const;
  const std::vector<double>& profile_h_per_sr() const { return h_; }
  std::vector<double> efficiency_impact_deg() const;
  const std::vector<double>& efficiency_zeta() const { return zeta_; }
  /// 2π ∫₀^γ H sin θ dθ of the interpolated table (1 up to rounding).
  double profile_integral() const;

  /// H(θ) and ζ(θ_imp) with θ in radians, by linear interpolation; dH/dθ, dζ/dθ_imp per radian.
  double profile(double theta) const { return lerp(h_, theta * inv_h_step_, nullptr); }
  double efficiency(double theta_imp) const { return lerp(zeta_, theta_imp * inv_zeta_step_, nullptr); }

  /// f for one pair (1/mm²), without visibility: zero outside the cone or on a back face.
  /// s, m: sample position and unit normal; g: gun position; a: unit spray axis (−n).
  double influence(const double* s, const double* m, const double* g, const double* a) const {
    return evaluate(s, m, g, a, nullptr);
  }
  /// f and ∂f/∂d, where the gun moves as g = b + d·n with n = −a.
  double influence(const double* s, const double* m, const double* g, const double* a, double* df_dd) const {
    return evaluate(s, m, g, a, df_dd);
  }

 private:
  static double lerp(const std::vector<double>& t, double x, double* slope_per_step) {
    const int last = static_cast<int>(t.size()) - 1;
    if (!(x >= 0)) x = 0;
    int i = static_cast<int>(x);
    if (i >= last) {
      if (slope_per_step) *slope_per_step = 0;
      return t[last];
    }
    const double fr = x - i;
    if (slope_per_step) *slope_per_step = t[i + 1] - t[i];
    return t[i] + fr * (t[i + 1] - t[i]);
  }

  double evaluate(const double* s, const double* m, const double* g, const double* a, double* df_dd) const {
    const double rx = s[0] - g[0], ry = s[1] - g[1], rz = s[2] - g[2];
    return influence_from_products<false>(rx * rx + ry * ry + rz * rz, rx * a[0] + ry * a[1] + rz * a[2],
                                          rx * m[0] + ry * m[1] + rz * m[2], -(a[0] * m[0] + a[1] * m[1] + a[2] * m[2]),
                                          df_dd);
  }

 public:
  /// f (and ∂f/∂d) from the pair's dot products: |r|², r·a, r·m and n·m (n = −a). The objective
  /// keeps u = s − b per pair, so that r = u − d·n gives these without touching the points.
  /// Fast = true takes θ and θ_imp from acos01 (2e-8 rad, 1e-6 of the thickness at worst): the
  /// optimiser's inner loop uses it; every reported thickness uses std::acos (Fast = false).
  template <bool Fast>
  double influence_from_products(double rho2, double ra, double rm, double nm, double* df_dd) const {
    if (df_dd) *df_dd = 0;
    if (!(rho2 > 0) || ra <= 0 || ra * ra < cos2_gamma_ * rho2) return 0;  // outside the cone
    if (!(rm < 0)) return 0;                                               // the back of the surface
    const double inv_rho = 1.0 / std::sqrt(rho2);
    const double cos_t = std::min(1.0, ra * inv_rho);
    const double cos_imp = std::min(1.0, -rm * inv_rho);
    const double theta = Fast ? acos01(cos_t) : std::acos(cos_t);
    const double theta_imp = Fast ? acos01(cos_imp) : std::acos(cos_imp);
    double dh_step, dz_step;
    const double h = lerp(h_, theta * inv_h_step_, df_dd ? &dh_step : nullptr);
    const double z = lerp(zeta_, theta_imp * inv_zeta_step_, df_dd ? &dz_step : nullptr);
    const double inv_rho2 = inv_rho * inv_rho;
    const double f = cos_imp * h * z * inv_rho2;
    if (df_dd) {
      // With g = b + d·n and a = −n: dρ/dd = cos θ, d cos θ/dd = sin²θ/ρ, so dθ/dd = −sin θ/ρ;
      // d cos θ_imp/dd = (n·m − cos θ_imp cos θ)/ρ.
      const double sin_t = std::sqrt(std::max(0.0, 1 - cos_t * cos_t));
      const double dcos_imp = (nm - cos_imp * cos_t) * inv_rho;
      const double sin_imp = std::sqrt(std::max(0.0, 1 - cos_imp * cos_imp));
      const double dtheta = -sin_t * inv_rho;
      // θ_imp = 0 is a kink of |θ_imp|; ζ is flat there in every sane table, take 0.
      const double dtheta_imp = sin_imp > 1e-12 ? -dcos_imp / sin_imp : 0.0;
      const double dh = dh_step * inv_h_step_ * dtheta;
      const double dz = dz_step * inv_zeta_step_ * dtheta_imp;
      *df_dd = (dcos_imp * h * z + cos_imp * dh * z + cos_imp * h * dz) * inv_rho2 - 2 * f * cos_t * inv_rho;
    }
    return f;
  }

  /// acos on [0, 1] to 2e-8 rad (Abramowitz & Stegun 4.4.46) in a fifth of std::acos's time;
  /// std::acos was a third of a solve. (An accurate Chebyshev form cost as much as std::acos.)
  static double acos01(double x) {
    x = std::clamp(x, 0.0, 1.0);
    const double p =
        1.5707963050 +
        x * (-0.2145988016 +
             x * (0.0889789874 +
                  x * (-0.0501743046 +
                       x * (0.0308918810 + x * (-0.0170881256 + x * (0.0066700901 + x * -0.0012624911))))));
    return std::sqrt(1 - x) * p;
  }

 private:
  double gamma_deg_, gamma_rad_, cos_gamma_, cos2_gamma_, flow_;
  std::vector<double> h_;     // K values over [0, γ]
  std::vector<double> zeta_;  // 91 values over [0°, 90°]
  double inv_h_step_, inv_zeta_step_;
};

/// 2π ∫₀^γ H(θ) sin θ dθ, exactly, for H piecewise linear on an even grid over [0, γ] (γ in
/// radians): the normalisation of SPEC §2 (a calibration's Q is this integral of Q·H).
double integrate_profile(const std::vector<double>& h, double gamma_rad);

}  // namespace sprayplan
