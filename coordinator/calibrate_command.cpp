#include "calibrate_command.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "sprayplan/calibration.h"
#include "sprayplan/calibration_report.h"
#include "sprayplan/error.h"

namespace sprayplan::cli {

void add_calibrate_command(CLI::App& app, CalibrateArguments& a, CLI::App** command) {
  CLI::App* c = app.add_subcommand("calibrate", "fit the spray profile H, the cone angle and Q from a flat test panel");
  c->add_option("--stripe", a.stripe, "stripe readings across one pass: CSV y_mm,thickness_um");
  c->add_option("--spot", a.spot, "spot readings of a static gun: CSV r_mm,thickness_um or x_mm,y_mm,thickness_um");
  c->add_option("--distance", a.distance_mm, "gun to panel along the axis (mm)")->required();
  c->add_option("--speed", a.speed_mm_per_s, "stripe: traverse speed (mm/s)");
  c->add_option("--time", a.time_s, "spot: spray time (s)");
  c->add_option("--opening-angle", a.opening_angle_deg, "cone half-angle (degrees); default: fitted from the readings");
  c->add_option("--efficiency-csv", a.efficiency_csv,
                "deposition efficiency table impact_deg,zeta the plans will use (the panel measures H times zeta)");
  c->add_option("--degree", a.degree, "Bernstein degree of the profile (degree - 1 coefficients)")
      ->capture_default_str();
  c->add_option("-o,--output", a.out_dir, "output folder: profile.csv, calibration.json, calibration.svg")->required();
  *command = c;
}

int run_calibrate(const CalibrateArguments& a, const std::string& command_line) {
  if (a.stripe.empty() == a.spot.empty())
    throw usage_error("calibrate: give exactly one of --stripe FILE and --spot FILE");
  const PanelKind kind = a.stripe.empty() ? PanelKind::kSpot : PanelKind::kStripe;
  if (kind == PanelKind::kStripe && a.time_s != 0)
    throw usage_error("calibrate: --time belongs to --spot; a stripe takes --speed");
  if (kind == PanelKind::kSpot && a.speed_mm_per_s != 0)
    throw usage_error("calibrate: --speed belongs to --stripe; a spot takes --time");
  CalibrationOptions o;
  o.distance_mm = a.distance_mm;
  o.speed_mm_per_s = a.speed_mm_per_s;
  o.time_s = a.time_s;
  o.opening_angle_deg = a.opening_angle_deg;
  o.degree = a.degree;
  std::string why;
  if (!o.validate(kind, &why)) throw usage_error("calibrate: " + why);
  DepositionOptions d;
  d.efficiency_csv = a.efficiency_csv;
  if (!d.validate(&why)) throw usage_error("calibrate: " + why);
  const DepositionModel efficiency(d);
  const std::string path = kind == PanelKind::kStripe ? a.stripe : a.spot;
  const PanelMeasurements readings = read_panel_csv(path, kind);
  const CalibrationResult fit = calibrate(readings, o, efficiency);
  write_calibration(a.out_dir, readings, o, efficiency, fit, {path, command_line, a.efficiency_csv});
  std::printf(
      "sprayplan: wrote %s/{profile.csv,calibration.json,calibration.svg}: Q %.4g mm³/s, opening angle %.3g deg "
      "%s[%.3g, %.3g]; residual RMS %.3g um (%.3g %%), max %.3g um (%.3g %%)\n",
      a.out_dir.c_str(), fit.flow_rate_mm3_per_s, fit.opening_angle_deg,
      fit.opening_angle_fitted ? "fitted " : "given ", fit.opening_angle_lo_deg, fit.opening_angle_hi_deg,
      1e3 * fit.residual_rms_mm, 100 * fit.residual_rms_mm / fit.peak_mm, 1e3 * fit.residual_max_mm,
      100 * fit.residual_max_mm / fit.peak_mm);
  return 0;
}

void apply_calibration(const std::string& path, DepositionOptions& d) {
  std::ifstream in(path);
  if (!in) throw input_error("cannot read calibration '" + path + "': no such readable file");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  auto number = [&](const char* key) {
    if (!j.is_object() || !j.contains(key) || !j[key].is_number())
      throw input_error("calibration '" + path + "': no number '" + key +
                        "' (not a calibration.json of sprayplan calibrate)");
    return j[key].get<double>();
  };
  d.flow_rate_mm3_per_s = number("flow_rate_mm3_per_s");
  d.opening_angle_deg = number("opening_angle_deg");
  if (!j.contains("profile_csv") || !j["profile_csv"].is_string())
    throw input_error("calibration '" + path + "': no 'profile_csv'");
  const std::filesystem::path csv(j["profile_csv"].get<std::string>());
  d.profile_csv = csv.is_absolute() ? csv.string() : (std::filesystem::path(path).parent_path() / csv).string();
  d.flow_source = "calibration " + path;
}

}  // namespace sprayplan::cli
