#include "sprayplan/dist/coordinator.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <map>
#include <numeric>
#include <set>

#include "sprayplan/coating.h"
#include "sprayplan/dist/decomposition.h"
#include "sprayplan/dist/scheduler.h"
#include "sprayplan/error.h"
#include "sprayplan/objective.h"
#include "sprayplan/options_json.h"
#include "sprayplan/statistics.h"
#include "sprayplan/stopwatch.h"

namespace sprayplan::dist {

namespace {

void notice(const ProgressFn& progress, const std::string& phase) {
  if (progress) progress({phase, 0, 0, 0, 0, 0, 0});
}

/// A line for the log (ProgressEvent::detail): workers seen, patches assigned, reassigned, done.
void inform(const ProgressFn& progress, const std::string& phase, int done, int total, const std::string& line) {
  if (progress) progress({phase, 0, total, 0, done, 0, 0, line});
}

SolveSettings settings_of(const PlanOptions& o, const DepositionModel& m) {
  SolveSettings s;
  s.options_json = options_to_json(o).dump();
  s.profile_h_per_sr = m.profile_h_per_sr();
  s.efficiency_zeta = m.efficiency_zeta();
  return s;
}

}  // namespace

bool CoordinatorOptions::validate(std::string* error) const {
  std::string why;
  if (min_workers < 1)
    why = "min_workers must be >= 1, got " + std::to_string(min_workers);
  else if (!(worker_wait_s > 0))
    why = "worker_wait_s must be > 0";
  else if (!(patch_timeout_s >= 0))
    why = "patch_timeout_s must be >= 0";
  else if (!(ack_timeout_s > 0 && ack_timeout_s <= 3600))
    why = "ack_timeout_s must lie in (0, 3600] s";
  else if (job_id.size() > 200)
    why = "job_id must be at most 200 bytes";
  else if (job_id.find('~') != std::string::npos)
    why = "job_id must not contain '~' (it separates the content hash)";
  if (why.empty()) return true;
  if (error) *error = why;
  return false;
}

Coordinator::Coordinator(CoordinatorTransport& transport, CoordinatorOptions options)
    : transport_(transport), options_(std::move(options)) {}

DistributedResult Coordinator::run(Mesh mesh, const PlanOptions& requested, const ProgressFn& progress) {
  std::string why;
  if (!options_.validate(&why)) throw usage_error("invalid coordinator options: " + why);
  if (!requested.distribution.validate(&why)) throw usage_error("invalid distribution options: " + why);
  if (requested.solver == SolverKind::kNone)
    throw usage_error("a distributed run needs a solver (gauss-newton, lbfgsb or descent), not none");
  const auto t_start = Clock::now();
  PlanSetup setup = prepare_plan(std::move(mesh), requested, progress);
  PlanResult& r = setup.result;
  const PlanOptions& o = r.options;  // as the plan resolved them (the solver of a masked plan)
  DistributionReport dr;
  dr.transport = options_.transport_name;
  const DistributionOptions& cut = o.distribution;
  dr.patches = cut.patch_count();
  dr.job_id = options_.job_id.empty()
                  ? "job-" + std::to_string(std::chrono::system_clock::now().time_since_epoch().count()) + "-" +
                        std::to_string(getpid())
                  : options_.job_id;
  const GunLevel& finest = setup.levels.back();
  const Index m = r.samples.points.size(), n = finest.size();
  const int nlev = static_cast<int>(setup.levels.size());
  const int np = cut.patch_count();
  dr.setup_s = seconds_since(t_start);

  notice(progress, "decomposition");
  const auto t_dec = Clock::now();
  const SampleIndex index(r.samples.points.position, r.samples.points.normal);
  Decomposition dec = decompose(setup, index, o, np, cut.overlap, progress);
  dr.partition_imbalance = dec.partition.imbalance;
  dr.partition_edge_cut = dec.partition.edge_cut;
  if (dec.coarse_solved) dr.coarse = dec.coarse;
  dr.patch = dec.patch;

  JobDescription job;
  job.workpiece.vertices = r.mesh.vertices;
  job.workpiece.faces = r.mesh.faces;
  job.settings = settings_of(o, *r.model);
  job.patches = np;
  // The job travels under an id that carries its content's hash: the same id with other content
  // (another coordinator, another opening angle) is another job to every worker's cache.
  job.job_id = wire_job_id(dr.job_id, content_hash(job, dec.tasks));
  dr.job_key = job.job_id;
  for (PatchTask& t : dec.tasks) t.job_id = job.job_id;
  dr.decomposition_s = seconds_since(t_dec);

  SchedulerPolicy policy;
  policy.min_workers = options_.min_workers;
  policy.worker_wait_s = options_.worker_wait_s;
  policy.patch_timeout_s = options_.patch_timeout_s;
  policy.ack_timeout_s = options_.ack_timeout_s;
  PatchScheduler scheduler(job.job_id, np, policy, Clock::now());
  std::vector<PatchResult> results(static_cast<size_t>(np));
  // A result is used only if it is this job's (the id carries the content hash) and covers
  // exactly its patch's own guns and samples.
  auto matches_task = [&](const PatchResult& res, std::string* bad) {
    const PatchTask& task = dec.tasks[res.patch_id];
    const PatchTask::Level& tf = task.levels.back();
    if (!validate(res, bad, n, m)) return false;
    if (res.gun_ids != std::vector<Index>(tf.gun_ids.begin(), tf.gun_ids.begin() + tf.owned_guns) ||
        res.sample_ids != std::vector<Index>(task.sample_ids.begin(), task.sample_ids.begin() + task.owned_samples)) {
      *bad = "the result does not match its patch's guns and samples";
      return false;
    }
    return true;
  };
  std::set<std::string> contributors;
  for (const auto& [p, res] : options_.reuse) {
    std::string bad;
    if (p < 0 || p >= np || res.job_id != job.job_id || res.patch_id != p || !res.ok || !matches_task(res, &bad))
      continue;
    scheduler.mark_reused(p);
    results[p] = res;
    PatchReport& rep = dr.patch[p];
    rep.worker = res.worker_id;
    rep.pairs = res.pairs;
    rep.solve_s = res.total_s;
    rep.objective = res.objective;
    rep.result_bytes = payload_bytes(res);
    contributors.insert(res.worker_id);
  }
  dr.patches_reused = scheduler.reused();

  // Dispatch.
  notice(progress, "patches");
  const auto t_patches = Clock::now();
  JobStatus status;
  status.job_id = job.job_id;
  status.state = JobState::kRunning;
  status.phase = "patches";
  status.patches_total = np;
  status.patches_done = scheduler.done();
  if (!scheduler.finished()) {
    transport_.publish_job(job);
    dr.job_bytes = payload_bytes(job);
    for (const PatchTask& t : dec.tasks) {
      if (scheduler.patches()[t.patch_id].reused) continue;
      transport_.publish_task(t);
      dr.patch[t.patch_id].task_bytes = payload_bytes(t);
    }
    transport_.publish_status(status);
  }
  // Whatever ends the loop early (a failure, a cancel, a callback's exception), the job's data
  // is withdrawn from the workers.
  struct EndOnUnwind {
    CoordinatorTransport& transport;
    const std::string& id;
    int uncaught = std::uncaught_exceptions();
    ~EndOnUnwind() {
      if (std::uncaught_exceptions() > uncaught) {
        try {
          transport.end_job(id);
        } catch (...) {
        }
      }
    }
  } end_on_unwind{transport_, job.job_id};
  std::set<std::string> seen;
  int taken_back = scheduler.reassignments();
  while (!scheduler.finished()) {
    if (options_.cancelled && options_.cancelled()) {
      scheduler.cancel();
      transport_.end_job(job.job_id);
      throw JobCancelled();
    }
    const std::vector<WorkerInfo> workers = transport_.workers();
    for (const WorkerInfo& w : workers)
      if (w.alive && seen.insert(w.status.worker_id).second)
        inform(progress, "worker seen", scheduler.done(), np, "worker " + w.status.worker_id + " seen");
    const std::vector<Assignment> assignments = scheduler.step(workers, Clock::now());
    // A patch taken back in this step may be assigned again in it: the log says so in that order.
    if (scheduler.reassignments() > taken_back) {
      inform(progress, "patch reassigned", scheduler.done(), np,
             std::to_string(scheduler.reassignments() - taken_back) +
                 " patch(es) taken back (worker gone, silent past --ack-timeout or --patch-timeout)");
      taken_back = scheduler.reassignments();
    }
    for (const Assignment& a : assignments) {
      transport_.publish_assignment(a);
      inform(progress, "patch assigned", scheduler.done(), np,
             "patch " + std::to_string(a.patch_id) + " assigned to worker " + a.worker_id + " (attempt " +
                 std::to_string(a.attempt + 1) + ")");
    }
    if (scheduler.failed()) {
      transport_.end_job(job.job_id);
      throw environment_error(scheduler.failure());
    }
    std::optional<PatchResult> res = transport_.wait_result(std::chrono::milliseconds(200));
    if (!res || res->job_id != job.job_id || res->patch_id < 0 || res->patch_id >= np) continue;  // another job's
    std::string bad;
    const bool valid = !res->ok || matches_task(*res, &bad);
    if (!valid) res->error = bad;
    const PatchScheduler::Verdict v = scheduler.on_result(*res, valid, Clock::now());
    if (!res->ok || !valid)
      inform(progress, "patch failed", scheduler.done(), np,
             "patch " + std::to_string(res->patch_id) + " failed on worker " + res->worker_id + ": " + res->error);
    if (scheduler.failed()) {
      transport_.end_job(job.job_id);
      throw environment_error(scheduler.failure());
    }
    if (v != PatchScheduler::Verdict::kAccepted) continue;
    const PatchScheduler::Patch& s = scheduler.patches()[res->patch_id];
    PatchReport& rep = dr.patch[res->patch_id];
    rep.worker = res->worker_id;
    rep.attempts = s.attempt + 1;
    rep.pairs = res->pairs;
    rep.solve_s = res->total_s;
    rep.round_trip_s = seconds_since(s.assigned_at);
    rep.objective = res->objective;
    rep.result_bytes = payload_bytes(*res);
    contributors.insert(res->worker_id);
    if (options_.on_patch_done) options_.on_patch_done(*res);
    results[res->patch_id] = std::move(*res);
    status.patches_done = scheduler.done();
    transport_.publish_status(status);
    if (progress) {
      char line[160];
      std::snprintf(line, sizeof line, " in %.2f s (%d of %d done)", rep.round_trip_s, scheduler.done(), np);
      progress({"patches", 0, np, 0, scheduler.done(), rep.objective, 0,
                "patch " + std::to_string(res->patch_id) + " done by worker " + res->worker_id + line});
    }
  }
  if (scheduler.first_assignment())
    dr.worker_wait_s = std::chrono::duration<double>(*scheduler.first_assignment() - t_patches).count();
  dr.reassignments = scheduler.reassignments();
  dr.duplicate_results = scheduler.duplicates();
  transport_.end_job(job.job_id);
  dr.workers = static_cast<int>(contributors.size());
  dr.rejected_messages = transport_.rejected();
  dr.patches_s = seconds_since(t_patches);

  const Stitched st = stitch(results, n, m);
  Eigen::VectorXd d = st.distance_mm, t = st.time_s;
  // One descent reconciles the patch borders; with one patch there is nothing to reconcile and
  // the result is the local run's.
  const auto t_global = Clock::now();
  Reconciliation rec;
  if (np > 1 && cut.global_iterations > 0) {
    notice(progress, "global descent");
    rec = reconcile(setup, index, st, o, d, t, progress);
  } else {
    rec.level.level = nlev - 1;
    rec.level.spacing_mm = finest.spacing_mm;
    rec.level.guns = n;
  }
  LevelReport& global = rec.level;
  dr.global = global.solve;
  dr.global_wls = rec.wls.rounds;
  dr.global_kept_round = rec.wls.kept_round;
  dr.reconciled_guns = rec.free_guns;
  dr.reconciled_samples = rec.samples;
  global.seconds = seconds_since(t_global);
  dr.global_descent_s = global.seconds;
  r.hierarchy.levels.clear();
  if (dec.coarse_solved) r.hierarchy.levels.push_back(dr.coarse);
  r.hierarchy.levels.push_back(global);
  r.guns = GunState{finest.base, finest.direction, d, t, finest.interval};
  r.on_strip = finest.on_strip;
  // Told after the run: the peak now is the run's, not theirs.
  r.add_timing("decomposition", dr.decomposition_s, false);
  r.add_timing("patches", dr.patches_s, false);
  r.add_timing("global descent", dr.global_descent_s, false);
  finish_plan(r, *setup.backend, progress);

  // Per-patch errors and the seam band, on the final coating.
  for (int p = 0; p < np; ++p) {
    std::vector<std::uint8_t> mine(static_cast<size_t>(m));
    for (Index i = 0; i < m; ++i) mine[i] = dec.sample_owner[i] == p;
    dr.patch[p].owned = error_stats(r.samples.rel_error, mine);
  }
  std::vector<std::uint8_t> band =
      near_other_owner(r.samples.points.position, dec.sample_owner, o.footprint_radius_mm());
  for (Index i = 0; i < m; ++i) band[i] = band[i] && r.samples.interior[i];
  dr.seam_band = error_stats(r.samples.rel_error, band);
  dr.sample_patch = dec.sample_owner;
  dr.sample_seam_band = band;
  status.state = JobState::kSucceeded;
  status.phase = "done";
  status.objective = global.solve.final.z;
  transport_.publish_status(status);
  DistributedResult out;
  static_cast<PlanResult&>(out) = std::move(r);
  out.distribution = std::move(dr);
  add_to_outputs(out);
  return out;
}

}  // namespace sprayplan::dist
