#pragma once
// Calibration of the deposition model (SPEC §2) from a flat test panel: the spray profile H(θ),
// the cone half-angle γ and the effective flow rate Q, as a paint shop measures them.
//
// The gun stands at distance h over a flat panel, aimed straight at it. A panel point at radius
// ρ from the axis sees θ = atan(ρ/h) and, the panel being flat, θ_imp = θ, so SPEC §2 gives
//   A(ρ) = Q·t · H(θ) ζ(θ) cos³θ / h²                 (a spot sprayed for t seconds),
//   A(y) = (Q/v) ∫ H(θ) ζ(θ) cos³θ / h² dx,  ρ² = x² + y²   (a stripe traversed at speed v).
// With g = Q·H both are linear in g. g is fitted as
//   g(θ) = Σ_k a_k B_k((θ/γ)²),  B_k(s) = C(n,k) s^k (1 − s)^(n−k),  k = 0 … n − 2:
// Bernstein polynomials in s = (θ/γ)² without the two that reach the edge, so every candidate
// is even in θ (smooth on the axis) and has a double root at θ = γ (value and slope zero at the
// edge, as SPEC §2 asks of a profile). Tikhonov smoothing of the coefficients' second
// differences, its weight chosen by generalised cross-validation; γ, unless given, minimises the
// same GCV score over a search range. Q = 2π ∫₀^γ g sin θ dθ and H = g/Q (SPEC §2's
// normalisation). ζ is not fitted: it enters as the given table.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "sprayplan/deposition.h"
#include "sprayplan/mesh.h"

namespace sprayplan {

enum class PanelKind { kStripe, kSpot };

/// Thickness readings on the panel, in mm.
/// Stripe: `across_mm` is the offset across the stripe (y). Spot: `across_mm` is the radius, or
/// with `along_mm` set, (across, along) are grid coordinates (x, y) of the reading.
struct PanelMeasurements {
  PanelKind kind = PanelKind::kStripe;
  Eigen::VectorXd across_mm;
  Eigen::VectorXd along_mm;  // spot grid only; empty otherwise
  Eigen::VectorXd thickness_mm;

  Index size() const { return static_cast<Index>(thickness_mm.size()); }
  bool grid() const { return along_mm.size() > 0; }
};

/// Reads a panel CSV with a header naming its columns: stripe `y_mm,thickness_um`; spot
/// `r_mm,thickness_um` or `x_mm,y_mm,thickness_um` (`thickness_mm` is taken as well).
/// Error(kInput) naming the file and line for anything unreadable.
PanelMeasurements read_panel_csv(const std::string& path, PanelKind kind);

struct CalibrationOptions {
  double distance_mm = 0;     // h, gun to panel along the axis (required)
  double speed_mm_per_s = 0;  // v, stripe traverse speed (required for a stripe)
  double time_s = 0;          // t, spot spray time (required for a spot)
  /// γ in degrees; 0: fitted over [angle_min_deg, angle_max_deg].
  double opening_angle_deg = 0;
  double angle_min_deg = 3;
  double angle_max_deg = 45;
  /// Bernstein degree n (n − 1 basis functions). 12 follows a measured profile's shoulders
  /// and still leaves the smoothing something to choose from at 1 % noise.
  int degree = 12;
  /// Entries of the written profile table (the model's default K, so --profile-csv needs no
  /// resampling).
  int table_samples = 512;
  /// The panel's centre line (stripe) or spot centre is not assumed at the origin of the
  /// readings: it is fitted (set false to take the readings' origin as the axis).
  bool fit_centre = true;

  bool validate(PanelKind kind, std::string* error) const;
};

struct CalibrationResult {
  double opening_angle_deg = 0;
  bool opening_angle_fitted = false;
  /// γ values whose fit is statistically indistinguishable from the best (residual sum within
  /// 3.84 σ², the 95 % profile-likelihood interval): how well the data pin the edge down.
  double opening_angle_lo_deg = 0, opening_angle_hi_deg = 0;
  double flow_rate_mm3_per_s = 0;
  std::vector<double> theta_deg, h_per_sr;  // the table, evenly spaced over [0, γ]
  Index negative_entries_clamped = 0;       // table entries below zero set to zero
  double centre_across_mm = 0, centre_along_mm = 0;
  double smoothing = 0;             // the GCV-chosen Tikhonov weight (relative)
  double effective_parameters = 0;  // trace of the hat matrix
  Eigen::VectorXd predicted_mm;     // the fitted model at each reading
  double residual_rms_mm = 0, residual_max_mm = 0;
  double peak_mm = 0;            // the fitted model's largest thickness (the % base)
  double noise_estimate_mm = 0;  // σ from the residuals and the effective parameters
};

/// Fits H, γ and Q (see the top of this file). `efficiency` supplies ζ(θ_imp) (its profile and
/// flow rate are not used). Error(kUsage) for invalid options, Error(kInput) for readings that
/// cannot carry a fit (too few, no deposit, the spray beyond the search range).
CalibrationResult calibrate(const PanelMeasurements& readings, const CalibrationOptions& options,
                            const DepositionModel& efficiency);

/// The fitted model's thickness (mm) at readings of the same kind and centre, e.g. for a plot.
/// `across_mm` (and `along_mm` for a grid) as in PanelMeasurements, relative to the readings'
/// origin.
Eigen::VectorXd panel_thickness(const CalibrationResult& fit, PanelKind kind, const Eigen::VectorXd& across_mm,
                                const Eigen::VectorXd& along_mm, const CalibrationOptions& options,
                                const DepositionModel& efficiency);

}  // namespace sprayplan
