#pragma once
// `sprayplan worker` and `sprayplan coordinator`: the distributed roles over Fast DDS.

#include <CLI/CLI.hpp>
#include <string>

#include "plan_options.h"

namespace sprayplan::cli {

struct WorkerArguments {
  int domain = 0;
  std::string profile;
  std::string security;  // a make-pki.sh folder (docs/security.md); empty: no DDS-Security
  std::string id;
  int threads = 0;
  double idle_exit_s = 0;
  double lease_s = 2.0;
  bool quiet = false;
  std::string log_level = "warn";  // info: one line per patch taken, solved or failed
};

struct CoordinatorArguments {
  PlanArguments plan;
  int domain = 0;
  std::string profile;
  std::string security;
  int min_workers = 1;
  double worker_wait_s = 60;
  double patch_timeout_s = 0;
  double ack_timeout_s = 10;
  double max_worker_lease_s = 2;
  std::string job_id;
  double lease_s = 2.0;
};

void add_worker_command(CLI::App& app, WorkerArguments& args, CLI::App** command);
void add_coordinator_command(CLI::App& app, CoordinatorArguments& args, std::string& workpiece, std::string& out_dir,
                             std::string& config, CLI::App** command);
int run_worker(const WorkerArguments& args);

}  // namespace sprayplan::cli
