#include "dds_commands.h"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>

#include "dds_transport.h"
#include "progress.h"
#include "sprayplan/dist/worker.h"
#include "sprayplan/error.h"

namespace sprayplan::cli {

namespace {

std::atomic<dist::Worker*> g_worker{nullptr};

extern "C" void stop_worker(int) {
  // Only an atomic load and an atomic store: safe in a signal handler.
  if (dist::Worker* w = g_worker.load()) w->stop();
}

void add_dds_options(CLI::App& app, int& domain, std::string& profile, std::string& security, double& lease) {
  app.add_option("--domain", domain, "DDS domain id (0-232); every cell and every test its own")->required();
  app.add_option("--profile", profile,
                 "Fast DDS XML profile file (default: the built-in localhost-only profile: UDPv4 on "
                 "127.0.0.1)");
  app.add_option("--security", security,
                 "DDS-Security: this participant's folder from deploy/security/make-pki.sh (identity, CAs, governance, "
                 "permissions); default: none");
  app.add_option("--lease", lease, "liveliness lease (s): a worker that dies is noticed after about this long")
      ->capture_default_str();
}

}  // namespace

void add_worker_command(CLI::App& app, WorkerArguments& a, CLI::App** command) {
  CLI::App* w = app.add_subcommand("worker", "serve patches of distributed jobs until stopped (SIGINT/SIGTERM)");
  add_dds_options(*w, a.domain, a.profile, a.security, a.lease_s);
  w->add_option("--id", a.id, "worker id, unique in the domain (default: host:pid)");
  w->add_option("--threads", a.threads, "OpenMP threads for the solves (0: all cores)")->capture_default_str();
  w->add_option("--idle-exit", a.idle_exit_s, "leave after this many seconds without work (0: never)")
      ->capture_default_str();
  w->add_flag("-q,--quiet", a.quiet, "print nothing but errors");
  w->add_option("--log-level", a.log_level,
                "error, warn (default), info (one line per patch taken, solved or failed, for a journal) or debug")
      ->capture_default_str();
  *command = w;
}

void add_coordinator_command(CLI::App& app, CoordinatorArguments& a, std::string& workpiece, std::string& out_dir,
                             std::string& config, CLI::App** command) {
  CLI::App* c = app.add_subcommand("coordinator", "run one job over DDS workers and write its outputs");
  c->add_option("workpiece", workpiece, "mesh file")->required();
  c->add_option("-o,--output", out_dir, "output folder")->required();
  add_model_options(*c, a.plan);
  add_solver_options(*c, a.plan);
  add_distribution_options(*c, a.plan, false);
  add_dds_options(*c, a.domain, a.profile, a.security, a.lease_s);
  c->add_option("--min-workers", a.min_workers, "wait for this many workers before assigning")->capture_default_str();
  c->add_option("--worker-wait", a.worker_wait_s, "fail (exit 4) when they have not come after this many seconds")
      ->capture_default_str();
  c->add_option("--patch-timeout", a.patch_timeout_s, "reassign a patch silent this many seconds (0: never)")
      ->capture_default_str();
  c->add_option("--ack-timeout", a.ack_timeout_s,
                "a worker must take up an assignment within this many seconds, else the patch goes to another "
                "and that worker is passed over for the job")
      ->capture_default_str();
  c->add_option("--max-worker-lease", a.max_worker_lease_s,
                "ignore workers whose liveliness lease is longer (s): bounds how long a dead worker goes unnoticed")
      ->capture_default_str();
  c->add_option("--job-id", a.job_id, "job id (default: from the time and process id)");
  c->add_option("--config", config,
                "JSON file of options: keys are the long option names or report.json parameters keys (a report's "
                "parameters repeat its run)");
  *command = c;
}

int run_worker(const WorkerArguments& a) {
  if (a.threads < 0 || a.threads > max_threads())
    throw usage_error("--threads must lie in [0, " + std::to_string(max_threads()) +
                      "] (0: all cores; at most 4 per hardware thread), got " + std::to_string(a.threads));
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  const std::string id = a.id.empty() ? std::string(host) + ":" + std::to_string(getpid()) : a.id;
  dist::DdsOptions dds;
  dds.domain_id = a.domain;
  dds.profile_file = a.profile;
  dds.security_dir = a.security;
  dds.lease_s = a.lease_s;
  dds.participant_name = "sprayplan worker " + id;
  std::string why;
  if (!dds.validate(&why)) throw usage_error(why);
  dist::WorkerOptions wo;
  wo.worker_id = id;
  const cli::LogLevel level = a.quiet ? cli::LogLevel::kError : cli::parse_log_level(a.log_level);
  wo.log = [level](bool warning, const std::string& line) {
    if (level < (warning ? cli::LogLevel::kWarn : cli::LogLevel::kInfo)) return;
    std::fprintf(stderr, "sprayplan: %s: %s\n", warning ? "warning" : "info", line.c_str());
    std::fflush(stderr);
  };
  wo.threads = a.threads;
  wo.idle_exit_s = a.idle_exit_s;
  if (!wo.validate(&why)) throw usage_error(why);
  auto transport = dist::make_dds_worker_transport(dds, id);
  dist::Worker worker(*transport, wo);
  g_worker = &worker;
  std::signal(SIGINT, stop_worker);
  std::signal(SIGTERM, stop_worker);
  if (!a.quiet) std::fprintf(stderr, "sprayplan: worker %s serving domain %d\n", id.c_str(), a.domain);
  const dist::WorkerSummary s = worker.run();
  g_worker = nullptr;
  if (!a.quiet)
    std::fprintf(stderr, "sprayplan: worker %s leaves: %d patches solved, %d failed, %.1f s busy\n", id.c_str(),
                 s.patches_solved, s.patches_failed, s.busy_s);
  return 0;
}

}  // namespace sprayplan::cli
