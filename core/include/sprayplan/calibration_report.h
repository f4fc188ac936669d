#pragma once
// What `sprayplan calibrate` writes (docs/calibration.md): DIR/profile.csv, the table
// `theta_deg,h` exactly as --profile-csv reads it; DIR/calibration.json, the fitted Q, γ with
// its range, the residuals in µm and in % of the fitted peak, and what the panel cannot tell;
// DIR/calibration.svg, the readings against the fit and the fitted profile.

#include <string>

#include "sprayplan/calibration.h"

namespace sprayplan {

struct CalibrationRunInfo {
  std::string readings_path;
  std::string command_line;
  std::string efficiency_csv;  // empty: the default ζ
};

/// Writes the three files into `dir` (created if missing), replaced together with the JSON last.
/// Error(kEnvironment) when it cannot.
void write_calibration(const std::string& dir, const PanelMeasurements& readings, const CalibrationOptions& options,
                       const DepositionModel& efficiency, const CalibrationResult& fit, const CalibrationRunInfo& info);

}  // namespace sprayplan
