#pragma once
// `sprayplan calibrate`: the deposition model from a flat test panel (calibration.h), and
// `--calibration FILE` of plan and evaluate, which takes a calibration's H, γ and Q.

#include <CLI/CLI.hpp>
#include <string>

#include "sprayplan/deposition.h"

namespace sprayplan::cli {

struct CalibrateArguments {
  std::string stripe, spot, out_dir, efficiency_csv;
  double distance_mm = 0, speed_mm_per_s = 0, time_s = 0, opening_angle_deg = 0;
  int degree = 12;
};

void add_calibrate_command(CLI::App& app, CalibrateArguments& args, CLI::App** command);
int run_calibrate(const CalibrateArguments& args, const std::string& command_line);

/// Sets the profile table, the opening angle and the flow rate from a calibration.json
/// (its profile.csv beside it). Error(kInput) naming the file when it is not one.
void apply_calibration(const std::string& path, DepositionOptions& deposition);

}  // namespace sprayplan::cli
