#pragma once
// The coordinator role (ARCHITECTURE): one job's lifecycle over a transport. Set up samples and
// gun levels, cut the workpiece into patches with halos (decomposition.h), publish the job and
// the tasks, let the scheduler (scheduler.h) assign patches to workers and take them back,
// collect the results (a duplicate or late one changes nothing), stitch (each gun takes its owner
// patch's values), run one global descent over all guns and samples to reconcile the boundaries,
// and finish with the same final statistics as a local run. This file's run() is only the wiring.

#include <functional>
#include <map>
#include <stdexcept>
#include <string>

#include "sprayplan/dist/distribution_report.h"
#include "sprayplan/dist/transport.h"
#include "sprayplan/planner.h"

namespace sprayplan::dist {

/// How the coordinator runs the job's patches; what the job is cut into is the plan options'
/// `distribution` (planner.h).
struct CoordinatorOptions {
  int min_workers = 1;         // wait for this many live workers before assigning
  double worker_wait_s = 60;   // then fail (exit 4) if they have not come
  double patch_timeout_s = 0;  // reassign a patch whose worker is alive but silent this long; 0: never
  /// A worker must show an assignment (busy on the patch, or its result) within this, else the
  /// patch goes to another worker and this one is passed over for the job (scheduler.h).
  double ack_timeout_s = 10;
  std::string job_id;          // default: derived from the time and process; at most 200 bytes
  std::string transport_name;  // for the report: "in-process" or "fast-dds"
  /// Polled about every 0.2 s while the patches run; true ends the job (Error kCancelled).
  std::function<bool()> cancelled;
  /// Results finished before (a journal's), by patch id: used if they match their task exactly
  /// (same job content, same guns and samples), never assigned again.
  std::map<int, PatchResult> reuse;
  /// Called with every accepted result as it arrives (e.g. to journal it).
  std::function<void(const PatchResult&)> on_patch_done;
  bool validate(std::string* error) const;
};

/// Thrown by Coordinator::run when `cancelled` said so: the job's data was withdrawn.
struct JobCancelled : std::runtime_error {
  JobCancelled() : std::runtime_error("the job was cancelled") {}
};

class Coordinator {
 public:
  Coordinator(CoordinatorTransport& transport, CoordinatorOptions options);
  /// Runs the whole job; throws Error(kEnvironment) when no worker comes or a patch fails
  /// everywhere. The result's `distribution` holds the per-patch figures.
  DistributedResult run(Mesh mesh, const PlanOptions& options, const ProgressFn& progress = {});

 private:
  CoordinatorTransport& transport_;
  CoordinatorOptions options_;
};

/// `sprayplan plan --workers N --patches P`: the same coordinator and workers, with worker
/// threads in this process over the in-process transport. Each worker gets cores/N OpenMP
/// threads (at least one); the coordinator's own phases use all of them.
/// options.distribution gives the workers (at least one), the patches and the overlap.
DistributedResult run_in_process(Mesh mesh, const PlanOptions& options, CoordinatorOptions coordinator,
                                 const ProgressFn& progress = {});

}  // namespace sprayplan::dist
