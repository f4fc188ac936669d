#include "sprayplan/calibration.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <sstream>

#include "mesh_io_internal.h"
#include "sprayplan/error.h"

namespace sprayplan {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180;

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on P_n; n = 16 integrates the stripe's
/// smooth integrand to far below any gauge's resolution).
struct GaussLegendre {
  std::vector<double> x, w;
  explicit GaussLegendre(int n) : x(static_cast<size_t>(n)), w(static_cast<size_t>(n)) {
    for (int i = 0; i < n; ++i) {
      double z = std::cos(kPi * (i + 0.75) / (n + 0.5)), dp = 1;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1, p1 = z;
        for (int k = 2; k <= n; ++k) {
          const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
          p0 = p1, p1 = p2;
        }
        dp = n * (z * p1 - p0) / (z * z - 1);
        const double dz = p1 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-15) break;
      }
      x[static_cast<size_t>(i)] = z;
      w[static_cast<size_t>(i)] = 2 / ((1 - z * z) * dp * dp);
    }
  }
};

const GaussLegendre& gauss16() {
  static const GaussLegendre g(16);
  return g;
}
constexpr int kStripePanels = 8;  // composite panels along the traverse

/// The n − 1 Bernstein basis values B_k(s), k = 0 … n − 2, at s = (θ/γ)².
void basis(double s, int n, double* out) {
  s = std::clamp(s, 0.0, 1.0);
  double pw[32], qw[32];  // s^k and (1 − s)^k; degree ≤ 24 (validate)
  pw[0] = qw[0] = 1;
  for (int k = 1; k <= n; ++k) pw[k] = pw[k - 1] * s, qw[k] = qw[k - 1] * (1 - s);
  double binom = 1;
  for (int k = 0; k <= n - 2; ++k) {
    out[k] = binom * pw[k] * qw[n - k];
    binom = binom * (n - k) / (k + 1);
  }
}

/// ζ(θ) cos³θ / h²: what the panel takes per unit of g = Q·H at angle θ (flat panel, θ_imp = θ).
double panel_kernel(double theta, double h, const DepositionModel& eff) {
  const double c = std::cos(theta);
  return eff.efficiency(theta) * c * c * c / (h * h);
}

/// Calls visit(θ, weight) over the quadrature of one reading: the reading's thickness is
/// Σ weight · g(θ). ρ is the radius (spot) or the offset across the stripe.
template <class Visit>
void reading_quadrature(PanelKind kind, double rho, double gamma, const CalibrationOptions& o,
                        const DepositionModel& eff, Visit&& visit) {
  const double h = o.distance_mm;
  const double reach = h * std::tan(gamma);
  if (kind == PanelKind::kSpot) {
    const double theta = std::atan(std::abs(rho) / h);
    if (theta < gamma) visit(theta, o.time_s * panel_kernel(theta, h, eff));
    return;
  }
  const double y = std::abs(rho);
  if (y >= reach) return;
  const double half = std::sqrt(reach * reach - y * y);
  const GaussLegendre& g = gauss16();
  const double panel = half / kStripePanels;
  for (int p = 0; p < kStripePanels; ++p)
    for (size_t q = 0; q < g.x.size(); ++q) {
      const double x = panel * (p + 0.5 * (g.x[q] + 1));
      const double theta = std::atan(std::sqrt(x * x + y * y) / h);
      if (theta >= gamma) continue;
      // Both halves of the traverse (the integrand is even in x), at speed v.
      visit(theta, 2 * 0.5 * panel * g.w[q] * panel_kernel(theta, h, eff) / o.speed_mm_per_s);
    }
}

struct Centre {
  double across = 0, along = 0;
};

Eigen::VectorXd radii(const PanelMeasurements& r, const Centre& c) {
  Eigen::VectorXd rho(r.size());
  for (Index m = 0; m < r.size(); ++m) {
    const double dx = r.across_mm[m] - c.across;
    rho[m] = r.grid() ? std::hypot(dx, r.along_mm[m] - c.along) : dx;
  }
  return rho;
}

/// Robust GCV (Lukas 2006; ρ > 1): plain GCV picks a far too small smoothing now and then,
/// and the noise it then fits moves both the profile and γ.
constexpr double kGcvRho = 1.5;

struct Fit {
  double gamma = 0, gcv = INFINITY, rss = INFINITY, trace = 0, lambda = 0;
  Eigen::VectorXd a;
};

/// min ½ xᵀP x − qᵀx over x ≥ 0 for a positive definite P: Lawson & Hanson's active set (Solving
/// Least Squares Problems, ch. 23) on the normal equations, which are K × K here. `free`
/// returns the passive set, for the hat matrix.
Eigen::VectorXd nnls(const Eigen::MatrixXd& p, const Eigen::VectorXd& q, std::vector<int>& free) {
  const int k = static_cast<int>(p.cols());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(k);
  std::vector<char> passive(static_cast<size_t>(k), 0);
  const double tol = 1e-13 * q.cwiseAbs().maxCoeff();
  auto solve_passive = [&] {
    std::vector<int> idx;
    for (int j = 0; j < k; ++j)
      if (passive[static_cast<size_t>(j)]) idx.push_back(j);
    const Index np = static_cast<Index>(idx.size());
    Eigen::MatrixXd pp(np, np);
    Eigen::VectorXd qp(np);
    for (Index a = 0; a < np; ++a) {
      qp[a] = q[idx[static_cast<size_t>(a)]];
      for (Index b = 0; b < np; ++b) pp(a, b) = p(idx[static_cast<size_t>(a)], idx[static_cast<size_t>(b)]);
    }
    const Eigen::VectorXd zp = pp.ldlt().solve(qp);
    Eigen::VectorXd z = Eigen::VectorXd::Zero(k);
    for (Index a = 0; a < np; ++a) z[idx[static_cast<size_t>(a)]] = zp[a];
    return z;
  };
  for (int outer = 0; outer < 3 * k; ++outer) {
    const Eigen::VectorXd w = q - p * x;
    int t = -1;
    for (int j = 0; j < k; ++j)
      if (!passive[static_cast<size_t>(j)] && w[j] > tol && (t < 0 || w[j] > w[t])) t = j;
    if (t < 0) break;
    passive[static_cast<size_t>(t)] = 1;
    for (int inner = 0; inner < 3 * k; ++inner) {
      const Eigen::VectorXd z = solve_passive();
      double alpha = 1;
      bool feasible = true;
      for (int j = 0; j < k; ++j)
        if (passive[static_cast<size_t>(j)] && z[j] <= 0) {
          feasible = false;
          alpha = std::min(alpha, x[j] / (x[j] - z[j]));
        }
      if (feasible) {
        x = z;
        break;
      }
      x += alpha * (z - x);
      for (int j = 0; j < k; ++j)
        if (passive[static_cast<size_t>(j)] && x[j] <= 0) passive[static_cast<size_t>(j)] = 0, x[j] = 0;
    }
  }
  free.clear();
  for (int j = 0; j < k; ++j)
    if (passive[static_cast<size_t>(j)]) free.push_back(j);
  return x;
}

/// Design matrix: thickness at each reading per unit coefficient.
Eigen::MatrixXd design(const PanelMeasurements& r, const Eigen::VectorXd& rho, double gamma,
                       const CalibrationOptions& o, const DepositionModel& eff) {
  const int n = o.degree, k = n - 1;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(r.size(), k);
  double b[32];
  for (Index i = 0; i < r.size(); ++i)
    reading_quadrature(r.kind, rho[i], gamma, o, eff, [&](double theta, double w) {
      basis((theta / gamma) * (theta / gamma), n, b);
      for (int c = 0; c < k; ++c) a(i, c) += w * b[c];
    });
  return a;
}

/// The regularised, non-negative least-squares fit at one γ and one centre, its smoothing
/// chosen by GCV. Non-negative Bernstein coefficients make g ≥ 0 everywhere: without that, a
/// cone wider than the spray fits the gauge noise beyond its edge, and γ runs away.
Fit fit_at(const PanelMeasurements& r, const Eigen::VectorXd& rho, double gamma, const CalibrationOptions& o,
           const DepositionModel& eff) {
  const int k = o.degree - 1;
  const Index m = r.size();
  const Eigen::MatrixXd a = design(r, rho, gamma, o, eff);
  // Second differences of the coefficients, the two dropped edge coefficients counted as the
  // zeros they are: the profile is smoothed into its edge too.
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(k, k);
  for (int row = 0; row < k; ++row)
    for (int c = 0; c < 3; ++c) {
      const int col = row + c;
      if (col < k) d(row, col) = c == 1 ? -2.0 : 1.0;
    }
  const double ata_trace = a.squaredNorm();
  Fit best;
  best.gamma = gamma;
  if (!(ata_trace > 0)) return best;  // no reading inside this cone
  const double scale = ata_trace / d.squaredNorm();
  const Eigen::MatrixXd ata = a.transpose() * a, dtd = d.transpose() * d;
  const Eigen::VectorXd atb = a.transpose() * r.thickness_mm;
  const double btb = r.thickness_mm.squaredNorm();
  std::vector<int> free;
  for (int e = 0; e <= 48; ++e) {
    const double lambda = std::pow(10.0, -10 + 0.25 * e);
    const Eigen::MatrixXd lhs = ata + lambda * scale * dtd;
    const Eigen::VectorXd coef = nnls(lhs, atb, free);
    const double rss = std::max(0.0, btb - 2 * coef.dot(atb) + coef.dot(ata * coef));
    // Hat matrix trace over the free coefficients (the active constraints fix the others).
    double tr = 0;
    if (!free.empty()) {
      const Index nf = static_cast<Index>(free.size());
      Eigen::MatrixXd g(nf, nf), l(nf, nf);
      for (Index u = 0; u < nf; ++u)
        for (Index v = 0; v < nf; ++v) {
          g(u, v) = ata(free[static_cast<size_t>(u)], free[static_cast<size_t>(v)]);
          l(u, v) = lhs(free[static_cast<size_t>(u)], free[static_cast<size_t>(v)]);
        }
      tr = l.ldlt().solve(g).trace();
    }
    if (!(kGcvRho * tr < static_cast<double>(m) - 0.5)) continue;
    const double gcv = static_cast<double>(m) * rss / ((m - kGcvRho * tr) * (m - kGcvRho * tr));
    if (gcv < best.gcv) best.gcv = gcv, best.rss = rss, best.trace = tr, best.lambda = lambda, best.a = coef;
  }
  return best;
}

/// Golden-section minimum of f over [lo, hi].
double golden(double lo, double hi, int iterations, const std::function<double(double)>& f) {
  const double r = (std::sqrt(5.0) - 1) / 2;
  double x1 = hi - r * (hi - lo), x2 = lo + r * (hi - lo), f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < iterations; ++i) {
    if (f1 < f2)
      hi = x2, x2 = x1, f2 = f1, x1 = hi - r * (hi - lo), f1 = f(x1);
    else
      lo = x1, x1 = x2, f1 = f2, x2 = lo + r * (hi - lo), f2 = f(x2);
  }
  return f1 < f2 ? x1 : x2;
}

/// Thickness-weighted mean position of the positive readings: the axis of a symmetric pattern.
Centre centroid(const PanelMeasurements& r) {
  Centre c;
  double sum = 0;
  for (Index m = 0; m < r.size(); ++m) {
    const double w = std::max(0.0, r.thickness_mm[m]);
    sum += w;
    c.across += w * r.across_mm[m];
    if (r.grid()) c.along += w * r.along_mm[m];
  }
  if (sum > 0) c.across /= sum, c.along /= sum;
  return c;
}

double value_at(const std::vector<double>& table, double theta, double gamma) {
  const double x = theta / gamma * static_cast<double>(table.size() - 1);
  if (!(x >= 0)) return table.front();
  const size_t i = static_cast<size_t>(x);
  if (i + 1 >= table.size()) return x > static_cast<double>(table.size() - 1) ? 0.0 : table.back();
  const double fr = x - static_cast<double>(i);
  return table[i] + fr * (table[i + 1] - table[i]);
}

}  // namespace

bool CalibrationOptions::validate(PanelKind kind, std::string* error) const {
  std::ostringstream why;
  auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  if (!positive(distance_mm))
    why << "distance_mm must be a positive number of mm (gun to panel), got " << distance_mm;
  else if (kind == PanelKind::kStripe && !positive(speed_mm_per_s))
    why << "speed_mm_per_s must be a positive traverse speed (mm/s) for a stripe, got " << speed_mm_per_s;
  else if (kind == PanelKind::kSpot && !positive(time_s))
    why << "time_s must be a positive spray time (s) for a spot, got " << time_s;
  else if (!(opening_angle_deg == 0 || (opening_angle_deg > 0 && opening_angle_deg < 89)))
    why << "opening_angle_deg must be 0 (fitted) or lie in (0, 89) degrees, got " << opening_angle_deg;
  else if (!(angle_min_deg > 0 && angle_min_deg < angle_max_deg && angle_max_deg < 89))
    why << "angle_min_deg and angle_max_deg must satisfy 0 < min < max < 89, got " << angle_min_deg << " and "
        << angle_max_deg;
  else if (degree < 4 || degree > 24)
    why << "degree must lie in [4, 24], got " << degree;
  else if (table_samples < 256 || table_samples > 1 << 20)
    why << "table_samples must lie in [256, 1048576], got " << table_samples;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

PanelMeasurements read_panel_csv(const std::string& path, PanelKind kind) {
  std::ifstream in(path);
  if (!in) throw input_error("cannot read panel readings '" + path + "': no such readable file");
  // Gauges export with ';' as often as with ','.
  auto split = [](std::string s) {
    std::replace(s.begin(), s.end(), ';', ',');
    return io::split_csv_cells(std::move(s));
  };
  std::string line;
  int number = 0;
  std::vector<std::string> header;
  while (header.empty() && std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    header = split(line);
  }
  const std::string what = "panel readings '" + path + "'";
  std::map<std::string, size_t> col;
  for (size_t k = 0; k < header.size(); ++k) col[header[k]] = k;
  const bool um = col.count("thickness_um") > 0;
  if (!um && !col.count("thickness_mm"))
    throw input_error(what + " line " + std::to_string(number) +
                      ": the header must name thickness_um (or thickness_mm)");
  const std::string thick = um ? "thickness_um" : "thickness_mm";
  std::vector<std::string> coords;
  if (kind == PanelKind::kStripe) {
    if (!col.count("y_mm")) throw input_error(what + ": a stripe's header must be y_mm,thickness_um");
    coords = {"y_mm"};
  } else if (col.count("x_mm") && col.count("y_mm")) {
    coords = {"x_mm", "y_mm"};
  } else if (col.count("r_mm")) {
    coords = {"r_mm"};
  } else {
    throw input_error(what + ": a spot's header must be r_mm,thickness_um or x_mm,y_mm,thickness_um");
  }
  std::vector<double> across, along, t;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    const std::vector<std::string> cells = split(line);
    auto value = [&](const std::string& name) {
      const size_t k = col.at(name);
      const std::string where = what + " line " + std::to_string(number);
      if (k >= cells.size()) throw input_error(where + ": too few columns (no " + name + ")");
      char* end = nullptr;
      const double v = std::strtod(cells[k].c_str(), &end);
      if (cells[k].empty() || *end != '\0')
        throw input_error(where + ": " + name + " is not a number: '" + io::quote_token(cells[k]) + "'");
      if (!std::isfinite(v) || std::abs(v) > 1e6)
        throw input_error(where + ": " + name + " is not a sane finite value");
      return v;
    };
    across.push_back(value(coords[0]));
    if (coords.size() == 2) along.push_back(value(coords[1]));
    t.push_back(value(thick) * (um ? 1e-3 : 1.0));
    if (coords[0] == "r_mm" && across.back() < 0)
      throw input_error(what + " line " + std::to_string(number) + ": r_mm must be >= 0");
  }
  PanelMeasurements r;
  r.kind = kind;
  r.across_mm = Eigen::Map<Eigen::VectorXd>(across.data(), static_cast<Index>(across.size()));
  if (!along.empty()) r.along_mm = Eigen::Map<Eigen::VectorXd>(along.data(), static_cast<Index>(along.size()));
  r.thickness_mm = Eigen::Map<Eigen::VectorXd>(t.data(), static_cast<Index>(t.size()));
  return r;
}

CalibrationResult calibrate(const PanelMeasurements& r, const CalibrationOptions& o, const DepositionModel& eff) {
  std::string why;
  if (!o.validate(r.kind, &why)) throw usage_error("calibration: " + why);
  const int k = o.degree - 1;
  if (r.size() < k + 4)
    throw input_error("calibration: " + std::to_string(r.size()) + " readings cannot carry a fit of " +
                      std::to_string(k) + " profile coefficients; give at least " + std::to_string(k + 4));
  if (!(r.thickness_mm.maxCoeff() > 0)) throw input_error("calibration: no reading shows any deposit");

  Centre centre;
  const bool radial = r.kind == PanelKind::kSpot && !r.grid();
  if (o.fit_centre && !radial) centre = centroid(r);
  Eigen::VectorXd rho = radii(r, centre);

  // γ must at least reach the farthest reading that holds a clear deposit (a tenth of the
  // largest reading): a narrower cone cannot explain it.
  double reach_needed = 0;
  for (Index m = 0; m < r.size(); ++m)
    if (r.thickness_mm[m] > 0.1 * r.thickness_mm.maxCoeff()) reach_needed = std::max(reach_needed, std::abs(rho[m]));
  const double gamma_floor = std::atan(reach_needed / o.distance_mm) / kDeg;

  auto fit_gamma = [&](double gamma_deg) { return fit_at(r, rho, gamma_deg * kDeg, o, eff); };
  // The axis within 5 % of the readings' span of its estimate, one coordinate at a time.
  auto refine_centre = [&](double gamma) {
    auto along_axis = [&](double Centre::*coord, const Eigen::VectorXd& v) {
      const double span = 0.05 * (v.maxCoeff() - v.minCoeff());
      centre.*coord = golden(centre.*coord - span, centre.*coord + span, 30, [&](double c) {
        Centre t = centre;
        t.*coord = c;
        return fit_at(r, radii(r, t), gamma, o, eff).gcv;
      });
    };
    along_axis(&Centre::across, r.across_mm);
    if (r.grid()) along_axis(&Centre::along, r.along_mm);
    rho = radii(r, centre);
  };
  Fit best;
  std::vector<Fit> scan;
  double rss_min = 0, sigma2_min = 0;
  const bool fitted = o.opening_angle_deg == 0;
  if (fitted) {
    const double lo = std::max(o.angle_min_deg, gamma_floor);
    if (lo >= o.angle_max_deg)
      throw input_error("calibration: the deposit reaches " + std::to_string(reach_needed) +
                        " mm from the axis, beyond a " + std::to_string(o.angle_max_deg) + " deg cone at " +
                        std::to_string(o.distance_mm) + " mm");
    auto rescan = [&] {
      scan.clear();
      for (double g = lo; g <= o.angle_max_deg + 1e-9; g += 0.5) scan.push_back(fit_gamma(g));
      const Fit& least =
          *std::min_element(scan.begin(), scan.end(), [](const Fit& a, const Fit& b) { return a.rss < b.rss; });
      rss_min = least.rss;
      sigma2_min = least.rss / std::max(1.0, static_cast<double>(r.size()) - least.trace);
    };
    // γ by the same criterion as the smoothing: a wider cone can mimic a narrower one, but
    // only at the price of effective parameters, which the robust GCV charges for. (The
    // narrowest cone within a few σ² of the least residual, tried too, ran 1–2° low on a
    // smooth edge.)
    auto least_gcv = [&] {
      return static_cast<size_t>(
          std::min_element(scan.begin(), scan.end(), [](const Fit& a, const Fit& b) { return a.gcv < b.gcv; }) -
          scan.begin());
    };
    rescan();
    if (o.fit_centre && !radial) {
      refine_centre(scan[least_gcv()].gamma);
      rescan();
    }
    best = scan[least_gcv()];
  } else {
    if (o.fit_centre && !radial) refine_centre(o.opening_angle_deg * kDeg);
    best = fit_gamma(o.opening_angle_deg);
  }
  if (best.a.size() == 0)
    throw input_error("calibration: no reading lies inside the spray cone; check --distance and the readings' units");

  CalibrationResult out;
  out.opening_angle_deg = best.gamma / kDeg;
  out.opening_angle_fitted = fitted;
  out.opening_angle_lo_deg = out.opening_angle_hi_deg = out.opening_angle_deg;
  const double dof = std::max(1.0, static_cast<double>(r.size()) - best.trace);
  out.noise_estimate_mm = std::sqrt(fitted ? sigma2_min : best.rss / dof);
  if (fitted) {
    // The profile-likelihood interval: every γ whose residual sum is within χ²₁(95 %) σ² of
    // the least.
    for (const Fit& f : scan)
      if (f.rss <= rss_min + 3.84 * sigma2_min) {
        out.opening_angle_lo_deg = std::min(out.opening_angle_lo_deg, f.gamma / kDeg);
        out.opening_angle_hi_deg = std::max(out.opening_angle_hi_deg, f.gamma / kDeg);
      }
  }
  out.centre_across_mm = centre.across;
  out.centre_along_mm = centre.along;
  out.smoothing = best.lambda;
  out.effective_parameters = best.trace;

  const int nt = o.table_samples;
  std::vector<double> g(static_cast<size_t>(nt)), b(static_cast<size_t>(k));
  out.theta_deg.resize(static_cast<size_t>(nt));
  for (int i = 0; i < nt; ++i) {
    const double u = static_cast<double>(i) / (nt - 1);
    basis(u * u, o.degree, b.data());
    double v = 0;
    for (int c = 0; c < k; ++c) v += best.a[c] * b[static_cast<size_t>(c)];
    if (v < 0) ++out.negative_entries_clamped, v = 0;
    g[static_cast<size_t>(i)] = v;
    out.theta_deg[static_cast<size_t>(i)] = out.opening_angle_deg * u;
  }
  // The table the model will use is this one, linearly interpolated: Q is its integral, so
  // that a gun of the planner deposits exactly what the panel showed.
  out.flow_rate_mm3_per_s = integrate_profile(g, best.gamma);
  if (!(out.flow_rate_mm3_per_s > 0)) throw input_error("calibration: the fitted profile is zero over the whole cone");
  out.h_per_sr.resize(g.size());
  for (size_t i = 0; i < g.size(); ++i) out.h_per_sr[i] = g[i] / out.flow_rate_mm3_per_s;

  out.predicted_mm = panel_thickness(out, r.kind, r.across_mm, r.along_mm, o, eff);
  const Eigen::VectorXd res = out.predicted_mm - r.thickness_mm;
  out.residual_rms_mm = std::sqrt(res.squaredNorm() / static_cast<double>(r.size()));
  out.residual_max_mm = res.cwiseAbs().maxCoeff();
  Eigen::VectorXd at_axis = Eigen::VectorXd::Constant(1, centre.across), along;
  if (r.grid()) along = Eigen::VectorXd::Constant(1, centre.along);
  if (radial) at_axis[0] = 0;
  out.peak_mm = std::max(out.predicted_mm.maxCoeff(), panel_thickness(out, r.kind, at_axis, along, o, eff)[0]);
  return out;
}

Eigen::VectorXd panel_thickness(const CalibrationResult& fit, PanelKind kind, const Eigen::VectorXd& across,
                                const Eigen::VectorXd& along, const CalibrationOptions& o, const DepositionModel& eff) {
  const double gamma = fit.opening_angle_deg * kDeg;
  const bool grid = along.size() > 0;
  const bool radial = kind == PanelKind::kSpot && !grid;
  Eigen::VectorXd out = Eigen::VectorXd::Zero(across.size());
  for (Index m = 0; m < across.size(); ++m) {
    const double dx = across[m] - (radial ? 0.0 : fit.centre_across_mm);
    const double rho = grid ? std::hypot(dx, along[m] - fit.centre_along_mm) : dx;
    double sum = 0;
    reading_quadrature(kind, rho, gamma, o, eff, [&](double theta, double w) {
      sum += w * fit.flow_rate_mm3_per_s * value_at(fit.h_per_sr, theta, gamma);
    });
    out[m] = sum;
  }
  return out;
}

}  // namespace sprayplan
