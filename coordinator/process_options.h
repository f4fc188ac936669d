#pragma once
// The process inputs of plan and evaluate (docs/calibration.md): --calibration, the process
// settings that give Q, the tolerance band, density, masks and keep-out volumes.

#include <CLI/CLI.hpp>
#include <string>

#include "sprayplan/planner.h"

namespace sprayplan::cli {

struct ProcessArguments {
  std::string calibration;
  bool flow_rate_given = false, opening_angle_given = false;
};

void add_process_options(CLI::App& app, PlanOptions& plan, ProcessArguments& args);
/// Q from exactly one source (--flow-rate, --feed-rate with --solids, --calibration, or the
/// default); Error(kUsage) naming the options that conflict.
void finalise_process(PlanOptions& plan, const ProcessArguments& args);

}  // namespace sprayplan::cli
