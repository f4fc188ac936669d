#include "sprayplan/calibration_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sprayplan/atomic_file.h"
#include "sprayplan/error.h"

namespace sprayplan {

namespace {

using json = nlohmann::ordered_json;

const char* kind_name(const PanelMeasurements& r) {
  return r.kind == PanelKind::kStripe ? "stripe" : r.grid() ? "spot grid" : "spot radial";
}

std::vector<std::string> not_identified(const PanelMeasurements& r, const CalibrationResult& fit) {
  std::ostringstream gamma;
  if (fit.opening_angle_fitted)
    gamma << "opening angle: the profile falls smoothly to zero, so the cone's last degrees carry deposits below the "
             "gauge noise; every angle in opening_angle_range_deg ["
          << fit.opening_angle_lo_deg << ", " << fit.opening_angle_hi_deg
          << "] fits as well (95 %); the one given is the robust-GCV choice";
  else
    gamma << "opening angle: given (--opening-angle), not fitted";
  std::vector<std::string> out = {
      gamma.str(),
      "efficiency zeta: a flat panel under a perpendicular gun has theta_imp = theta, so only H*zeta is measured; H "
      "is the reading divided by the efficiency table used; another zeta needs a panel sprayed at an angle",
      "distance law: one distance cannot test the model's spreading with distance (1/|r|^2 and cos theta_imp); the "
      "profile is exact at distance_mm",
      "flow rate: Q is the effective rate of dried film deposited at normal impact; feed rate, solids and the panel's "
      "transfer efficiency are inside it and cannot be told apart"};
  if (r.kind == PanelKind::kStripe)
    out.push_back(
        "asymmetry: a stripe integrates the pattern along the traverse, so the fit assumes an axisymmetric pattern; an "
        "elliptic one shows only its cross-section (measure a spot grid to see it); the pass must be single and at "
        "constant speed");
  else if (!r.grid())
    out.push_back("asymmetry: readings by radius assume an axisymmetric pattern");
  return out;
}

/// An SVG polyline through (x, y) in data units mapped into the box [x0, x0 + w] × [y0, y0 + h].
struct Plot {
  double x0, y0, w, h, xmin, xmax, ymin, ymax;
  double px(double x) const { return x0 + w * (x - xmin) / (xmax - xmin); }
  double py(double y) const { return y0 + h - h * (y - ymin) / (ymax - ymin); }
};

void axes(std::FILE* f, const Plot& p, const char* xlabel, const char* ylabel, const char* title) {
  std::fprintf(f, "<rect x='%.1f' y='%.1f' width='%.1f' height='%.1f' fill='none' stroke='#444'/>\n", p.x0, p.y0, p.w,
               p.h);
  for (int i = 0; i <= 4; ++i) {
    double xv = p.xmin + (p.xmax - p.xmin) * i / 4, yv = p.ymin + (p.ymax - p.ymin) * i / 4;
    // A tick a rounding error off zero reads as 0, not as 0.00284.
    if (std::abs(xv) < 1e-3 * (p.xmax - p.xmin)) xv = 0;
    if (std::abs(yv) < 1e-3 * (p.ymax - p.ymin)) yv = 0;
    std::fprintf(f, "<text x='%.1f' y='%.1f' font-size='11' text-anchor='middle'>%.3g</text>\n", p.px(xv),
                 p.y0 + p.h + 14, xv);
    std::fprintf(f, "<text x='%.1f' y='%.1f' font-size='11' text-anchor='end'>%.3g</text>\n", p.x0 - 4, p.py(yv) + 4,
                 yv);
  }
  std::fprintf(f, "<text x='%.1f' y='%.1f' font-size='12' text-anchor='middle'>%s</text>\n", p.x0 + p.w / 2,
               p.y0 + p.h + 30, xlabel);
  std::fprintf(
      f, "<text x='%.1f' y='%.1f' font-size='12' text-anchor='middle' transform='rotate(-90 %.1f %.1f)'>%s</text>\n",
      p.x0 - 42, p.y0 + p.h / 2, p.x0 - 42, p.y0 + p.h / 2, ylabel);
  std::fprintf(f, "<text x='%.1f' y='%.1f' font-size='13' text-anchor='middle'>%s</text>\n", p.x0 + p.w / 2, p.y0 - 8,
               title);
}

void write_svg(const std::string& path, const PanelMeasurements& r, const CalibrationOptions& o,
               const DepositionModel& eff, const CalibrationResult& fit) {
  AtomicFile out(path);
  std::FILE* f = out.file();
  // Readings against their distance from the fitted axis (a grid folds onto its radius).
  Eigen::VectorXd x(r.size());
  for (Index m = 0; m < r.size(); ++m)
    x[m] = r.grid() ? std::hypot(r.across_mm[m] - fit.centre_across_mm, r.along_mm[m] - fit.centre_along_mm)
                    : r.across_mm[m] - (r.kind == PanelKind::kSpot ? 0.0 : fit.centre_across_mm);
  const int n = 400;
  const double lo = r.grid() ? 0.0 : x.minCoeff(), hi = x.maxCoeff();
  Eigen::VectorXd cx(n), across(n), along;
  for (int i = 0; i < n; ++i) cx[i] = lo + (hi - lo) * i / (n - 1);
  const bool shifted = r.kind == PanelKind::kStripe || r.grid();
  across = cx.array() + (shifted ? fit.centre_across_mm : 0.0);
  if (r.grid()) along = Eigen::VectorXd::Constant(n, fit.centre_along_mm);
  const Eigen::VectorXd curve = panel_thickness(fit, r.kind, across, along, o, eff);
  const double ymax = 1e3 * std::max(r.thickness_mm.maxCoeff(), curve.maxCoeff()) * 1.05;
  const double ymin = std::min(0.0, 1e3 * r.thickness_mm.minCoeff());
  std::fprintf(f, "<svg xmlns='http://www.w3.org/2000/svg' width='960' height='400' font-family='sans-serif'>\n");
  std::fprintf(f, "<rect width='960' height='400' fill='white'/>\n");
  const Plot a{70, 40, 380, 300, lo, hi > lo ? hi : lo + 1, ymin, ymax > ymin ? ymax : ymin + 1};
  const std::string title = std::string(kind_name(r)) + ": measured (dots) and fitted (line)";
  axes(f, a,
       r.grid()                     ? "radius from the fitted axis (mm)"
       : r.kind == PanelKind::kSpot ? "radius (mm)"
                                    : "offset across the stripe from its fitted centre (mm)",
       "thickness (um)", title.c_str());
  for (Index m = 0; m < r.size(); ++m)
    std::fprintf(f, "<circle cx='%.2f' cy='%.2f' r='1.6' fill='#1f77b4'/>\n", a.px(x[m]),
                 a.py(1e3 * r.thickness_mm[m]));
  std::fprintf(f, "<polyline fill='none' stroke='#d62728' stroke-width='1.8' points='");
  for (int i = 0; i < n; ++i) std::fprintf(f, "%.2f,%.2f ", a.px(cx[i]), a.py(1e3 * curve[i]));
  std::fprintf(f, "'/>\n");
  const double hmax = *std::max_element(fit.h_per_sr.begin(), fit.h_per_sr.end()) * 1.05;
  const Plot b{540, 40, 380, 300, 0, fit.opening_angle_deg, 0, hmax > 0 ? hmax : 1};
  std::ostringstream t2;
  t2.precision(4);
  t2 << "fitted H: gamma " << fit.opening_angle_deg << " deg, Q " << fit.flow_rate_mm3_per_s << " mm3/s";
  axes(f, b, "theta (deg)", "H (1/sr)", t2.str().c_str());
  std::fprintf(f, "<polyline fill='none' stroke='#2ca02c' stroke-width='1.8' points='");
  for (size_t i = 0; i < fit.h_per_sr.size(); i += 2)
    std::fprintf(f, "%.2f,%.2f ", b.px(fit.theta_deg[i]), b.py(fit.h_per_sr[i]));
  std::fprintf(f, "'/>\n");
  std::fprintf(f,
               "<text x='70' y='390' font-size='12'>residual RMS %.3g um (%.3g %% of the fitted peak), max %.3g um "
               "(%.3g %%)</text>\n",
               1e3 * fit.residual_rms_mm, 100 * fit.residual_rms_mm / fit.peak_mm, 1e3 * fit.residual_max_mm,
               100 * fit.residual_max_mm / fit.peak_mm);
  std::fprintf(f, "</svg>\n");
  out.commit();
}

}  // namespace

void write_calibration(const std::string& dir, const PanelMeasurements& r, const CalibrationOptions& o,
                       const DepositionModel& eff, const CalibrationResult& fit, const CalibrationRunInfo& info) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw environment_error("cannot create output folder '" + dir + "': " + ec.message());
  CommitGroup group;
  {
    AtomicFile out(dir + "/profile.csv");
    std::fprintf(out.file(), "theta_deg,h\n");
    for (size_t i = 0; i < fit.h_per_sr.size(); ++i)
      std::fprintf(out.file(), "%.17g,%.17g\n", fit.theta_deg[i], fit.h_per_sr[i]);
    out.commit();
  }
  write_svg(dir + "/calibration.svg", r, o, eff, fit);

  json rep;
  rep["sprayplan_version"] = SPRAYPLAN_VERSION;
  rep["command_line"] = info.command_line;
  rep["units"] = "mm";
  json setup = {{"distance_mm", o.distance_mm}};
  if (r.kind == PanelKind::kStripe)
    setup["speed_mm_per_s"] = o.speed_mm_per_s;
  else
    setup["time_s"] = o.time_s;
  rep["readings"] = {{"path", info.readings_path}, {"kind", kind_name(r)}, {"count", r.size()}, {"set_up", setup}};
  rep["flow_rate_mm3_per_s"] = fit.flow_rate_mm3_per_s;
  rep["opening_angle_deg"] = fit.opening_angle_deg;
  rep["opening_angle_fitted"] = fit.opening_angle_fitted;
  rep["opening_angle_range_deg"] = {fit.opening_angle_lo_deg, fit.opening_angle_hi_deg};
  rep["profile_csv"] = "profile.csv";
  rep["profile"] = {{"theta_deg", fit.theta_deg}, {"h_per_sr", fit.h_per_sr}};
  rep["efficiency"] = {{"csv", info.efficiency_csv.empty() ? std::string("default") : info.efficiency_csv},
                       {"impact_deg", eff.efficiency_impact_deg()},
                       {"zeta", eff.efficiency_zeta()}};
  rep["centre_mm"] = r.kind == PanelKind::kSpot && !r.grid()
                         ? json("readings are radii")
                         : json{{"across", fit.centre_across_mm}, {"along", fit.centre_along_mm}};
  const double peak = fit.peak_mm > 0 ? fit.peak_mm : 1.0;
  rep["residual"] = {{"rms_um", 1e3 * fit.residual_rms_mm},
                     {"max_um", 1e3 * fit.residual_max_mm},
                     {"rms_pct", 100 * fit.residual_rms_mm / peak},
                     {"max_pct", 100 * fit.residual_max_mm / peak},
                     {"percent_of", "the fitted peak thickness"},
                     {"fitted_peak_um", 1e3 * fit.peak_mm},
                     {"noise_estimate_um", 1e3 * fit.noise_estimate_mm}};
  rep["fit"] = {
      {"model",
       "flat panel, gun perpendicular at distance_mm: spot A(rho) = Q t H(theta) zeta(theta) cos^3(theta) / h^2, "
       "stripe A(y) = (Q/v) integral of the same over the traverse; theta = atan(rho/h)"},
      {"basis", "Q*H = sum_k a_k B_k((theta/gamma)^2), Bernstein of degree n without the two edge terms, a_k >= 0"},
      {"degree", o.degree},
      {"smoothing", "second differences of a_k, weight by robust GCV (rho = 1.5); gamma by the same score"},
      {"smoothing_weight", fit.smoothing},
      {"effective_parameters", fit.effective_parameters},
      {"negative_entries_clamped", fit.negative_entries_clamped}};
  rep["not_identified"] = not_identified(r, fit);
  std::ostringstream use;
  use << "sprayplan plan PART --calibration " << dir << "/calibration.json (or --profile-csv " << dir
      << "/profile.csv --opening-angle " << fit.opening_angle_deg << " --flow-rate " << fit.flow_rate_mm3_per_s << ")";
  rep["use"] = use.str();
  AtomicFile out(dir + "/calibration.json");
  const std::string text = rep.dump(2);
  std::fwrite(text.data(), 1, text.size(), out.file());
  std::fputc('\n', out.file());
  out.commit();
  group.commit();
}

}  // namespace sprayplan
