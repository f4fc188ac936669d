#pragma once
// The job service and its clients over DDS (issue 9):
//   sprayplan serve --domain D --state-dir DIR [--profile F] [--security DIR] [--max-queued N]
//   sprayplan submit WORKPIECE --domain D -o DIR [plan options] [--wait] [--timeout S]
//   sprayplan jobs --domain D [--json]
//   sprayplan cancel JOB_ID --domain D
// Topics and types: idl/dds_service.h; the journal: idl/job_journal.h.

#include <CLI/CLI.hpp>
#include <string>

#include "plan_options.h"

namespace sprayplan::cli {

struct ServeArguments {
  int domain = 0;
  std::string profile, security, state_dir;  // security: a make-pki.sh folder (docs/security.md)
  int max_queued = 16;
  int keep_results = 32;
  int min_workers = 1;
  double worker_wait_s = 60, ack_timeout_s = 10, patch_timeout_s = 0, lease_s = 2, max_worker_lease_s = 2;
  bool quiet = false;
};

struct SubmitArguments {
  PlanArguments plan;
  int domain = 0;
  std::string profile, security, workpiece, out_dir, job_id;
  bool wait = false;
  double timeout_s = 0;
};

struct JobsArguments {
  int domain = 0;
  std::string profile, security;
  bool json = false;
  double wait_s = 2;
};

struct CancelArguments {
  int domain = 0;
  std::string profile, security, job_id;
  double timeout_s = 5;
};

struct ServiceCommands {
  CLI::App *serve = nullptr, *submit = nullptr, *jobs = nullptr, *cancel = nullptr;
};

ServiceCommands add_service_commands(CLI::App& app, ServeArguments& serve, SubmitArguments& submit, JobsArguments& jobs,
                                     CancelArguments& cancel);
int run_serve(const ServeArguments& a);
int run_submit(SubmitArguments& a, CLI::App& command);
int run_jobs(const JobsArguments& a);
int run_cancel(const CancelArguments& a);

}  // namespace sprayplan::cli
