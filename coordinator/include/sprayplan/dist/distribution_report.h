#pragma once
// How a distributed run went: the per-patch figures, the scheduler's counts, the coordinator's
// own phases. The coordinator fills it while it runs; add_to_outputs puts it into the outputs
// (report.json "distribution", samples.csv's patch and seam-band columns, report.html's patch
// table, picture and global stages) through PlanResult::additions, so core's writers know
// nothing of distribution.

#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/hierarchy.h"
#include "sprayplan/planner.h"
#include "sprayplan/statistics.h"

namespace sprayplan::dist {

/// One patch of a distributed run, for report.json.
struct PatchReport {
  int patch_id = 0;
  std::string worker;
  int attempts = 0;
  Index owned_samples = 0, halo_samples = 0, owned_guns = 0, halo_guns = 0;
  double area_mm2 = 0;
  std::int64_t pairs = 0;
  double solve_s = 0;                            // on the worker
  double round_trip_s = 0;                       // from assignment to result, on the coordinator
  std::size_t task_bytes = 0, result_bytes = 0;  // payload
  double objective = 0;                          // the patch's own final Z
  ErrorStats owned;                              // final errors over the patch's own samples
};

/// How a distributed run went (empty for a local run).
struct DistributionReport {
  std::string transport;  // "in-process" or "fast-dds"
  std::string job_id;
  std::string job_key;  // the id the job travelled under: job_id~content hash
  int patches = 0;
  int patches_reused = 0;  // finished before this run (a journal's), not solved again
  int workers = 0;         // that delivered results
  double partition_imbalance = 1;
  Index partition_edge_cut = 0;
  int reassignments = 0;
  int duplicate_results = 0;
  std::int64_t rejected_messages = 0;
  double setup_s = 0, decomposition_s = 0, patches_s = 0, global_descent_s = 0;
  double worker_wait_s = 0;                           // from publishing the tasks to the first assignment (discovery)
  std::size_t job_bytes = 0;                          // the workpiece and settings, once
  LevelReport coarse;                                 // the coarsest level, solved globally by the coordinator
  SolverSummary global;                               // the reconciling descent
  Index reconciled_guns = 0, reconciled_samples = 0;  // its free guns and its samples (the seam band's)
  std::vector<WlsRound> global_wls;                   // the weighted rounds after it (round 0 = the descent)
  int global_kept_round = 0;
  std::vector<PatchReport> patch;
  std::vector<Index> sample_patch;             // owner patch of every sample
  std::vector<std::uint8_t> sample_seam_band;  // 1 inside the seam band below
  /// Samples within R of a patch boundary (and farther than R from the workpiece boundary):
  /// where seams would show.
  ErrorStats seam_band;
};

/// A distributed run's result: the plan, and how the distribution went.
struct DistributedResult : PlanResult {
  DistributionReport distribution;
};

/// Sets result.additions from result.distribution.
void add_to_outputs(DistributedResult& result);

}  // namespace sprayplan::dist
