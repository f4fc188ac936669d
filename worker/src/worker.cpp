#include "sprayplan/dist/worker.h"

#include <omp.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <thread>

#include "sprayplan/error.h"
#include "sprayplan/hierarchy.h"
#include "sprayplan/planner.h"
#include "sprayplan/stopwatch.h"

namespace sprayplan::dist {

namespace {

std::string host_name() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "localhost";
  return buf;
}
}  // namespace

bool WorkerOptions::validate(std::string* error) const {
  std::string why;
  if (worker_id.empty())
    why = "worker_id must not be empty";
  else if (threads < 0)
    why = "threads must be >= 0, got " + std::to_string(threads);
  else if (!(idle_exit_s >= 0))
    why = "idle_exit_s must be >= 0";
  else if (!(status_period_s > 0 && status_period_s <= 10))
    why = "status_period_s must lie in (0, 10]";
  if (why.empty()) return true;
  if (error) *error = why;
  return false;
}

JobContext make_job_context(std::shared_ptr<const JobDescription> job, int threads) {
  JobContext c;
  const SolveSettings& s = job->settings;
  c.options = solve_options(s);
  c.model = std::make_shared<const DepositionModel>(c.options.deposition.opening_angle_deg,
                                                    c.options.deposition.flow_rate_mm3_per_s, s.profile_h_per_sr,
                                                    s.efficiency_zeta);
  c.backend = make_occlusion_backend(c.options.visibility, job->workpiece, threads);
  c.job = std::move(job);
  return c;
}

PatchResult solve_patch(const JobContext& ctx, const PatchTask& task, const std::string& worker_id) {
  const auto t0 = Clock::now();
  PatchResult r;
  r.job_id = task.job_id;
  r.patch_id = task.patch_id;
  r.worker_id = worker_id;
  try {
    // The same derivation as a local plan's: the worker solves with the options the coordinator
    // resolved, not a copy of some of them.
    const PlanOptions& o = ctx.options;
    const HierarchyOptions h = o.hierarchy();
    std::vector<GunLevel> levels(task.levels.size());
    for (size_t l = 0; l < levels.size(); ++l) {
      levels[l].spacing_mm = task.levels[l].spacing_mm;
      levels[l].base = task.levels[l].base;
      levels[l].direction = task.levels[l].direction;
      levels[l].on_strip = task.levels[l].on_strip;
      levels[l].interval = {task.levels[l].distance_lo_mm, task.levels[l].distance_hi_mm};
    }
    // The round of the weighted least squares is chosen by the patch's own interior samples:
    // the halo's far edge is covered only partly by the patch's guns.
    std::vector<std::uint8_t> interior = task.interior;
    for (Index i = task.owned_samples; i < static_cast<Index>(interior.size()); ++i) interior[i] = 0;
    const SampleIndex index(task.sample_position, task.sample_normal);
    VisibilityOptions vis;
    vis.distance_min_mm = o.distance_min_mm;
    vis.distance_max_mm = o.distance_max_mm;
    vis.opening_angle_deg = o.deposition.opening_angle_deg;
    std::int64_t finest_pairs = 0;
    const VisibilityFn visibility = [&](const GunLevel& level, const Eigen::VectorXd& d, VisibilitySummary* summary) {
      const auto tv = Clock::now();
      PairSet p = compute_visibility(index, level.base, level.direction, d, vis, *ctx.backend, summary, level.interval);
      r.visibility_s += seconds_since(tv);
      finest_pairs = p.size();
      return p;
    };
    LevelStart start{task.start_distance_mm, task.start_time_s, task.start_scale};
    const HierarchyResult hr = solve_hierarchy(
        *ctx.model, {task.sample_position, task.sample_normal, task.target_mm, interior, &task.background_mm}, levels,
        visibility, h, {}, task.start_distance_mm.size() ? &start : nullptr);
    const PatchTask::Level& finest = task.levels.back();
    const Index own = finest.owned_guns;
    r.gun_ids.assign(finest.gun_ids.begin(), finest.gun_ids.begin() + own);
    r.distance_mm = hr.guns.distance_mm.head(own);
    r.time_s = hr.guns.time_s.head(own);
    r.sample_ids.assign(task.sample_ids.begin(), task.sample_ids.begin() + task.owned_samples);
    r.weight = hr.weights.size() ? Eigen::VectorXd(hr.weights.head(task.owned_samples))
                                 : Eigen::VectorXd::Ones(task.owned_samples);
    r.pairs = finest_pairs;
    for (const LevelReport& l : hr.levels) r.iterations.push_back(l.correction.iterations + l.solve.iterations);
    r.objective = hr.levels.empty() ? 0.0 : hr.levels.back().solve.final.z;
    r.kept_wls_round = hr.kept_round;
  } catch (const std::exception& e) {
    r.ok = false;
    r.error = e.what();
  }
  r.total_s = seconds_since(t0);
  r.solve_s = r.total_s - r.visibility_s;
  return r;
}

Worker::Worker(WorkerTransport& transport, WorkerOptions options)
    : transport_(transport), options_(std::move(options)) {}

WorkerSummary Worker::run() {
  WorkerSummary summary;
  if (options_.threads > 0) omp_set_num_threads(options_.threads);
  WorkerStatus status;
  status.worker_id = options_.worker_id;
  status.host = host_name();
  status.threads = options_.threads > 0 ? options_.threads : omp_get_max_threads();
  auto announce = [&](WorkerState state, const std::string& job, std::int32_t patch) {
    status.state = state;
    status.job_id = job;
    status.patch_id = patch;
    transport_.publish_status(status);
  };
  announce(WorkerState::kIdle, "", -1);
  std::map<std::string, JobContext> contexts;
  auto last_work = Clock::now();
  const auto period = std::chrono::milliseconds(static_cast<int>(1000 * options_.status_period_s));
  while (!stop_) {
    // A job that ended, or whose data its transport dropped (its coordinator is gone), leaves
    // nothing behind here: the model and the occlusion backend go with it.
    std::erase_if(contexts, [&](const auto& c) { return transport_.job_ended(c.first) || !transport_.job(c.first); });
    const std::optional<Assignment> a = transport_.wait_assignment(period);
    if (!a) {
      if (options_.idle_exit_s > 0 && seconds_since(last_work) > options_.idle_exit_s) break;
      announce(WorkerState::kIdle, "", -1);  // a heartbeat; DDS liveliness needs none, it is cheap
      continue;
    }
    if (a->worker_id != options_.worker_id || transport_.job_ended(a->job_id)) continue;
    // Busy at once: the acknowledgement the coordinator waits for (scheduler.h), also while the
    // job and the task are still on their way.
    announce(WorkerState::kBusy, a->job_id, a->patch_id);
    const std::string what = "patch " + std::to_string(a->patch_id) + " of job " + a->job_id;
    if (options_.log) options_.log(false, what + " taken (attempt " + std::to_string(a->attempt + 1) + ")");
    // The job and the task are durable, but they may arrive after the assignment.
    std::shared_ptr<const JobDescription> job;
    std::shared_ptr<const PatchTask> task;
    const auto wait_start = Clock::now();
    while (!stop_ && seconds_since(wait_start) < 60 && !(job && task) && !transport_.job_ended(a->job_id)) {
      if (!job) job = transport_.job(a->job_id);
      if (!task) task = transport_.task(a->job_id, a->patch_id);
      if (!(job && task)) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!(job && task)) {
      if (stop_ || transport_.job_ended(a->job_id)) continue;
      // Say so rather than sit on the patch: the coordinator gives it to another worker.
      PatchResult r;
      r.job_id = a->job_id;
      r.patch_id = a->patch_id;
      r.worker_id = options_.worker_id;
      r.attempt = a->attempt;
      r.ok = false;
      r.error = "worker " + options_.worker_id + ": the job or its task did not arrive within 60 s";
      if (options_.log) options_.log(true, what + ": " + r.error);
      transport_.publish_result(r);
      announce(WorkerState::kIdle, "", -1);
      continue;
    }
    const auto t0 = Clock::now();
    PatchResult r;
    try {
      auto it = contexts.find(a->job_id);
      if (it == contexts.end()) {
        contexts.clear();  // one job at a time is kept: a finished job's backend goes
        it = contexts.emplace(a->job_id, make_job_context(job, options_.threads)).first;
      }
      r = solve_patch(it->second, *task, options_.worker_id);
    } catch (const std::exception& e) {
      r.job_id = a->job_id;
      r.patch_id = a->patch_id;
      r.worker_id = options_.worker_id;
      r.ok = false;
      r.error = e.what();
    }
    r.attempt = a->attempt;
    transport_.publish_result(r);
    if (options_.log) {
      char took[64];
      std::snprintf(took, sizeof took, " in %.2f s", seconds_since(t0));
      options_.log(!r.ok, r.ok ? what + " solved" + took + " (" + std::to_string(r.pairs) + " pairs)"
                               : what + " failed" + took + ": " + r.error);
    }
    summary.busy_s += seconds_since(t0);
    (r.ok ? summary.patches_solved : summary.patches_failed) += 1;
    last_work = Clock::now();
    announce(WorkerState::kIdle, "", -1);
  }
  announce(WorkerState::kStopping, "", -1);
  return summary;
}

}  // namespace sprayplan::dist
