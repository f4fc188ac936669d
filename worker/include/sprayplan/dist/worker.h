#pragma once
// The worker role: announce itself, take the patches assigned to it, solve each with core/
// (visibility of its patch against the whole workpiece, the hierarchy with halo guns free and
// halo samples in the objective) and publish the result. Shaped like a Fast DDS example app:
// construct, run() until stop() or the idle limit, destroy.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "sprayplan/deposition.h"
#include "sprayplan/dist/transport.h"
#include "sprayplan/visibility.h"

namespace sprayplan::dist {

struct WorkerOptions {
  std::string worker_id;   // unique among the job's workers (default: host:pid)
  int threads = 0;         // OpenMP threads for this worker's solves; 0: all cores
  double idle_exit_s = 0;  // leave after this long without an assignment; 0: never
  double status_period_s = 0.5;
  /// One line per event for a journal: a patch taken, solved or failed (warning = false for the
  /// first two). Called from run()'s thread; unset: silent.
  std::function<void(bool warning, const std::string& line)> log;
  bool validate(std::string* error) const;
};

struct WorkerSummary {
  int patches_solved = 0;
  int patches_failed = 0;
  double busy_s = 0;
};

class Worker {
 public:
  Worker(WorkerTransport& transport, WorkerOptions options);
  /// Serves assignments until stop() or the idle limit.
  WorkerSummary run();
  /// Thread-safe; run() returns after the patch in hand (if any) is done.
  void stop() { stop_ = true; }

 private:
  WorkerTransport& transport_;
  WorkerOptions options_;
  std::atomic<bool> stop_{false};
};

/// What a worker keeps per job: the model and the occlusion backend, built once.
struct JobContext {
  std::shared_ptr<const JobDescription> job;
  PlanOptions options;  // the job's settings, parsed and validated once
  std::shared_ptr<const DepositionModel> model;
  std::shared_ptr<OcclusionBackend> backend;
};
/// Error(kEnvironment) when the backend cannot start here (e.g. EGL without a display), Error(kInput)
/// when the settings are invalid (validate(JobDescription) has refused those).
/// `threads`: the worker's OpenMP threads (bounds the EGL contexts; 0: all cores).
JobContext make_job_context(std::shared_ptr<const JobDescription> job, int threads = 0);

/// Solves one patch (what a worker does with an assignment); also used by the tests directly.
/// Never throws: a failure comes back as a result with ok = false and the reason.
PatchResult solve_patch(const JobContext& context, const PatchTask& task, const std::string& worker_id);

}  // namespace sprayplan::dist
