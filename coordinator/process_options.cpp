#include "process_options.h"

#include "calibrate_command.h"
#include "sprayplan/error.h"

namespace sprayplan::cli {

void add_process_options(CLI::App& app, PlanOptions& p, ProcessArguments& a) {
  // Marks, not values: whether Q and γ were given decides which source wins (finalise_process).
  if (CLI::Option* q = app.get_option_no_throw("--flow-rate"))
    q->each([&a](const std::string&) { a.flow_rate_given = true; });
  if (CLI::Option* g = app.get_option_no_throw("--opening-angle"))
    g->each([&a](const std::string&) { a.opening_angle_given = true; });
  app.add_option("--calibration", a.calibration,
                 "calibration.json of sprayplan calibrate: its profile, opening angle and flow rate");
  app.add_option("--feed-rate", p.process.feed_rate_ml_per_min,
                 "wet paint through the gun (ml/min); with --solids gives Q instead of --flow-rate");
  app.add_option("--solids", p.process.solids_volume_fraction, "volume solids of the paint, a fraction in (0, 1]");
  app.add_option("--transfer-efficiency", p.process.transfer_efficiency,
                 "share of the solids that stays on a flat panel at normal impact, (0, 1]; overspray past edges is "
                 "modelled, not in here")
      ->capture_default_str();
  app.add_option("--tolerance", p.tolerance_pct, "± band around the target (percent) for the report's area shares")
      ->capture_default_str();
  app.add_option("--density", p.density_g_per_cm3, "dried film density (g/cm³): material totals also in grams");
  app.add_option("--mask", p.mask.mesh_path,
                 "mesh of the regions that must stay bare (or a PLY vertex property 'mask' on the workpiece)");
  app.add_option("--mask-tolerance-um", p.mask.tolerance_um, "most deposit allowed on masked surface (µm)")
      ->capture_default_str();
  app.add_option("--keep-out", p.keep_out, "keep-out volumes where no gun may stand: JSON boxes (mm) or a closed mesh");
}

void finalise_process(PlanOptions& p, const ProcessArguments& a) {
  const bool process = p.process.given() || p.process.solids_volume_fraction != 0 || p.process.transfer_efficiency != 1;
  if (!a.calibration.empty()) {
    if (a.flow_rate_given || a.opening_angle_given || !p.deposition.profile_csv.empty() || process)
      throw usage_error(
          "--calibration sets the profile, the opening angle and the flow rate: give none of --flow-rate, "
          "--opening-angle, --profile-csv, --feed-rate with it");
    apply_calibration(a.calibration, p.deposition);
    return;
  }
  if (!process) {
    if (a.flow_rate_given) p.deposition.flow_source = "--flow-rate";
    return;
  }
  if (a.flow_rate_given)
    throw usage_error("--flow-rate and --feed-rate/--solids/--transfer-efficiency both give Q: give one");
  if (!p.process.given())
    throw usage_error("--solids and --transfer-efficiency scale --feed-rate: give --feed-rate too");
  if (p.process.solids_volume_fraction == 0)
    throw usage_error("--feed-rate needs --solids, the paint's volume solids as a fraction (0.45 for 45 %)");
  std::string why;
  if (!p.process.validate(&why)) throw usage_error(why);
  p.deposition.flow_rate_mm3_per_s = p.process.flow_rate_mm3_per_s();
  p.deposition.flow_source = "process settings";
}

}  // namespace sprayplan::cli
