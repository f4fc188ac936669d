#pragma once
// The plan options of SPEC §7 on a CLI11 (sub)command, bound to a PlanOptions.

#include <CLI/CLI.hpp>
#include <string>

#include "process_options.h"
#include "sprayplan/planner.h"

namespace sprayplan::cli {

struct PlanArguments {
  PlanOptions plan;
  std::string solver = "lbfgsb";
  std::string wls_solver;  // empty: the plan's default
  int threads = 0;         // 0: OpenMP's default (all cores)
  bool quiet = false;
  ProcessArguments process;
};

/// Deposition, distance and sampling options (shared by plan and evaluate).
void add_model_options(CLI::App& app, PlanArguments& args);
/// Everything `plan` takes beyond the model options.
void add_solver_options(CLI::App& app, PlanArguments& args);
/// `--patches P --overlap H --global-iterations N` (plan.distribution), and with `workers` the
/// `--workers N` of `plan` (the embedded, in-process distribution).
void add_distribution_options(CLI::App& app, PlanArguments& args, bool workers);
/// Resolves the solver name, bounds --threads and folds --units into unit_scale; throws
/// Error(kUsage) naming the bad option.
void finalise(PlanArguments& args);
/// The most OpenMP threads --threads accepts here.
int max_threads();

}  // namespace sprayplan::cli
