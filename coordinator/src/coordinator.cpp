#include "sprayplan/dist/coordinator.h"
#include "sprayplan/stopwatch.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <cstdio>
#include <set>

#include "sprayplan/error.h"
#include "sprayplan/objective.h"
#include "sprayplan/partition.h"
#include "sprayplan/statistics.h"

namespace sprayplan::dist {

namespace {

constexpr int kMaxAttempts = 3;  // a patch that fails on this many workers fails the job

void notice(const ProgressFn& progress, const std::string& phase) {
  if (progress) progress({phase, 0, 0, 0, 0, 0, 0});
}

/// A line for the log (ProgressEvent::detail): workers seen, patches assigned, reassigned, done.
void inform(const ProgressFn& progress, const std::string& phase, int done, int total, const std::string& line) {
  if (progress) progress({phase, 0, total, 0, done, 0, 0, line});
}

SolveSettings settings_of(const PlanOptions& o, const DepositionModel& m) {
  SolveSettings s;
  s.distance_min_mm = o.distance_min_mm;
  s.distance_max_mm = o.distance_max_mm;
  s.opening_angle_deg = m.opening_angle_deg();
  s.flow_rate_mm3_per_s = m.flow_rate();
  s.profile_h_per_sr = m.profile_h_per_sr();
  s.efficiency_zeta = m.efficiency_zeta();
  s.cd = o.cd;
  s.ct = o.ct;
  s.neighbour_angle_deg = o.neighbour_angle_deg;
  const HierarchyOptions h = o.hierarchy();
  s.reach_min_fraction = h.reach_min_fraction;
  s.solver = std::string(solver_name(o.solver));
  s.max_iterations = h.solver.max_iterations;
  s.relative_decrease = h.solver.relative_decrease;
  s.wls_rounds = h.wls_rounds;
  s.wls_max_iterations = h.wls_max_iterations;
  s.correction_iterations = h.correction_iterations;
  s.visibility = o.visibility;
  return s;
}

/// What the coordinator knows of a patch while the job runs.
struct PatchState {
  enum class Phase { kPending, kAssigned, kDone } phase = Phase::kPending;
  std::string worker;
  int attempt = -1;
  int failures = 0;
  Clock::time_point assigned_at;
  std::string last_error;
};

}  // namespace

bool CoordinatorOptions::validate(std::string* error) const {
  std::string why;
  if (patches < 1 || patches > 4096) why = "patches must lie in [1, 4096], got " + std::to_string(patches);
  else if (min_workers < 1) why = "min_workers must be >= 1, got " + std::to_string(min_workers);
  else if (!(worker_wait_s > 0)) why = "worker_wait_s must be > 0";
  else if (!(patch_timeout_s >= 0)) why = "patch_timeout_s must be >= 0";
  else if (global_iterations < 0) why = "global_iterations must be >= 0";
  else if (overlap < 1 || overlap > 4) why = "overlap must lie in [1, 4], got " + std::to_string(overlap);
  if (why.empty()) return true;
  if (error) *error = why;
  return false;
}

Coordinator::Coordinator(CoordinatorTransport& transport, CoordinatorOptions options)
    : transport_(transport), options_(std::move(options)) {}

PlanResult Coordinator::run(Mesh mesh, const PlanOptions& o, const ProgressFn& progress) {
  std::string why;
  if (!options_.validate(&why)) throw usage_error("invalid coordinator options: " + why);
  if (o.solver == SolverKind::kNone) throw usage_error("a distributed run needs a solver (lbfgsb or descent), not none");
  const auto t_start = Clock::now();
  PlanSetup setup = prepare_plan(std::move(mesh), o, progress);
  PlanResult& r = setup.result;
  DistributionReport& dr = r.distribution;
  dr.transport = options_.transport_name;
  dr.patches = options_.patches;
  dr.job_id = options_.job_id.empty()
                  ? "job-" + std::to_string(std::chrono::system_clock::now().time_since_epoch().count()) + "-" +
                        std::to_string(getpid())
                  : options_.job_id;
  const std::vector<GunLevel>& levels = setup.levels;
  const GunLevel& finest = levels.back();
  const EvaluatedPoints& samples = r.samples;
  const Index m = samples.points.size(), n = finest.size();
  const int nlev = static_cast<int>(levels.size());
  const int np = options_.patches;
  dr.setup_s = seconds_since(t_start);

  // Visibility of every level at the starting distance, on the whole workpiece: it decides the
  // halos (a fixed radius would miss the pairs across walls and channels).
  notice(progress, "decomposition");
  const auto t_dec = Clock::now();
  const double d_mid = 0.5 * (o.distance_min_mm + o.distance_max_mm);
  VisibilityOptions vis;
  vis.distance_min_mm = o.distance_min_mm;
  vis.distance_max_mm = o.distance_max_mm;
  vis.opening_angle_deg = o.deposition.opening_angle_deg;
  const SampleIndex index(samples.points.position, samples.points.normal);
  std::vector<PairsBySample> seen_by(static_cast<size_t>(nlev));
  PairSet finest_pairs;
  for (int l = nlev >= 2 ? 1 : 0; l < nlev; ++l) {
    const Eigen::VectorXd d = clamp_to(levels[l].interval, Eigen::VectorXd::Constant(levels[l].size(), d_mid));
    PairSet p = compute_visibility(index, levels[l].base, levels[l].direction, d, vis, *setup.backend, nullptr,
                                   levels[l].interval);
    seen_by[l] = transpose(p, m);
    if (l == nlev - 1) finest_pairs = std::move(p);
  }
  // The coarsest level is solved here, globally: it is cheap (a quarter of the finest guns at
  // three levels), it gives every patch the same start, and its transfer to the finest level is
  // the estimate of what guns outside a patch deposit on its halo. The workers solve the finer
  // levels. With one level the patches start from the paper's initialisation and the background
  // is the initial cover.
  ObjectiveOptions oo;
  oo.cd = o.cd;
  oo.ct = o.ct;
  oo.neighbour_max_angle_deg = o.neighbour_angle_deg;
  const int patch_first = nlev >= 2 ? 1 : 0;
  Eigen::VectorXd bg_d = clamp_to(finest.interval, Eigen::VectorXd::Constant(n, d_mid)), bg_t;
  Eigen::VectorXd start_d, start_t;
  double start_scale = 1;
  Objective finest_objective(*r.model, samples.points.position, samples.points.normal, samples.target_mm, finest.base,
                             finest.direction, finest_pairs, oo);
  if (patch_first == 1) {
    notice(progress, "coarse level");
    HierarchyOptions h = o.hierarchy();
    h.wls_rounds = 0;
    const VisibilityFn visibility = [&](const GunLevel& level, const Eigen::VectorXd& d, VisibilitySummary* sum) {
      return compute_visibility(index, level.base, level.direction, d, vis, *setup.backend, sum, level.interval);
    };
    const HierarchyResult coarse = solve_hierarchy(
        *r.model, {samples.points.position, samples.points.normal, samples.target_mm, samples.interior, nullptr},
        {levels[0]}, visibility, h, progress);
    dr.coarse = coarse.levels.front();
    transfer_level(levels[0].base, coarse.guns.distance_mm, coarse.guns.time_s, levels[1].base, start_d, start_t);
    start_scale = static_cast<double>(levels[0].size()) / levels[1].size();
    Eigen::VectorXd t_interp;
    transfer_level(levels[0].base, coarse.guns.distance_mm, coarse.guns.time_s, finest.base, bg_d, t_interp);
    bg_d = clamp_to(finest.interval, bg_d);
    bg_t = (static_cast<double>(levels[0].size()) / n) * t_interp;
    finest_objective.hold_means(bg_d, bg_t);
    bg_t *= finest_objective.best_time_scale(bg_d, bg_t);
  } else {
    bg_t = Eigen::VectorXd::Constant(n, finest_objective.best_common_time(bg_d));
  }
  const Points g0 = gun_positions(finest.base, finest.direction, bg_d);

  // Balance the patches' work, not just their area: a gun's solve work is its visible pairs
  // (walls, fillets and the strip have more per mm² than a flat top).
  PartitionOptions po;
  po.parts = np;
  po.face_work = Eigen::VectorXd::Zero(r.mesh.num_faces());
  for (Index j = 0; j < n; ++j)
    po.face_work[finest.workpiece_face[j]] += static_cast<double>(finest_pairs.offsets[j + 1] - finest_pairs.offsets[j]);
  PartitionSummary ps;
  const std::vector<Index> part = partition_faces(r.mesh, r.topology, po, &ps);
  dr.partition_imbalance = ps.imbalance;
  dr.partition_edge_cut = ps.edge_cut;
  std::vector<Index> sample_owner(static_cast<size_t>(m));
  for (Index i = 0; i < m; ++i) sample_owner[i] = part[samples.points.face[i]];
  std::vector<std::vector<Index>> gun_owner(static_cast<size_t>(nlev));
  for (int l = 0; l < nlev; ++l) {
    gun_owner[l].resize(static_cast<size_t>(levels[l].size()));
    for (Index j = 0; j < levels[l].size(); ++j) gun_owner[l][j] = part[levels[l].workpiece_face[j]];
  }

  std::vector<PatchTask> tasks(static_cast<size_t>(np));
  dr.patch.resize(static_cast<size_t>(np));
  for (int p = 0; p < np; ++p) {
    PatchTask& task = tasks[p];
    PatchReport& rep = dr.patch[p];
    rep.patch_id = p;
    rep.area_mm2 = ps.area_mm2[p];
    task.job_id = dr.job_id;
    task.patch_id = p;
    std::vector<Index> owned_samples;
    for (Index i = 0; i < m; ++i)
      if (sample_owner[i] == p) owned_samples.push_back(i);
    // The overlap, grown hop by hop through the visibility of the finest level:
    // G_k = G_{k-1} + the guns that see S_{k-1}, S_k = S_{k-1} + the samples G_{k-1} sees,
    // from G_0 = the patch's own guns and S_0 = its own samples. Coarser levels take their own
    // guns and those that see S_{hops-1}.
    std::vector<std::uint8_t> s_prev(static_cast<size_t>(m), 0), g_prev(static_cast<size_t>(n), 0);
    for (Index i : owned_samples) s_prev[i] = 1;
    for (Index j = 0; j < n; ++j) g_prev[j] = gun_owner.back()[j] == p;
    std::vector<std::uint8_t> s_core = s_prev;
    for (int hop = 1; hop <= options_.overlap; ++hop) {
      std::vector<std::uint8_t> s_next = s_prev, g_next = g_prev;
      for (Index i = 0; i < m; ++i)
        if (s_prev[i])
          for (std::int64_t k = seen_by.back().offsets[i]; k < seen_by.back().offsets[i + 1]; ++k) g_next[seen_by.back().gun[k]] = 1;
      for (Index j = 0; j < n; ++j)
        if (g_prev[j])
          for (std::int64_t k = finest_pairs.offsets[j]; k < finest_pairs.offsets[j + 1]; ++k) s_next[finest_pairs.samples[k]] = 1;
      if (hop == options_.overlap) s_core = s_prev;
      s_prev.swap(s_next);
      g_prev.swap(g_next);
    }
    const std::vector<std::uint8_t>& finest_problem_guns = g_prev;
    const std::vector<std::uint8_t>& problem_samples = s_prev;
    // Guns of each level: the patch's own, then those that see its samples.
    std::vector<std::vector<std::uint8_t>> in_problem(static_cast<size_t>(nlev));
    task.levels.resize(static_cast<size_t>(nlev - patch_first));
    for (int l = patch_first; l < nlev; ++l) {
      const Index nl = levels[l].size();
      std::vector<std::uint8_t>& use = in_problem[l];
      use.assign(static_cast<size_t>(nl), 0);
      std::vector<Index> own, halo;
      for (Index j = 0; j < nl; ++j)
        if (gun_owner[l][j] == p) own.push_back(j), use[j] = 1;
      if (l == nlev - 1) {
        for (Index j = 0; j < nl; ++j)
          if (finest_problem_guns[j] && !use[j]) use[j] = 2, halo.push_back(j);
      } else {
        for (Index i = 0; i < m; ++i)
          if (s_core[i])
            for (std::int64_t k = seen_by[l].offsets[i]; k < seen_by[l].offsets[i + 1]; ++k) {
              const Index j = seen_by[l].gun[k];
              if (!use[j]) use[j] = 2, halo.push_back(j);
            }
      }
      std::sort(halo.begin(), halo.end());
      PatchTask::Level& tl = task.levels[static_cast<size_t>(l - patch_first)];
      tl.spacing_mm = levels[l].spacing_mm;
      tl.owned_guns = static_cast<Index>(own.size());
      tl.gun_ids = own;
      tl.gun_ids.insert(tl.gun_ids.end(), halo.begin(), halo.end());
      const Index k = static_cast<Index>(tl.gun_ids.size());
      tl.base.resize(k, 3);
      tl.direction.resize(k, 3);
      tl.on_strip.resize(static_cast<size_t>(k));
      tl.distance_lo_mm.resize(k);
      tl.distance_hi_mm.resize(k);
      const bool own_interval = levels[l].interval.size() == nl;
      for (Index q = 0; q < k; ++q) {
        const Index j = tl.gun_ids[q];
        tl.base.row(q) = levels[l].base.row(j);
        tl.direction.row(q) = levels[l].direction.row(j);
        tl.on_strip[q] = levels[l].on_strip[j];
        tl.distance_lo_mm[q] = own_interval ? levels[l].interval.lo_mm[j] : o.distance_min_mm;
        tl.distance_hi_mm[q] = own_interval ? levels[l].interval.hi_mm[j] : o.distance_max_mm;
      }
      if (l == nlev - 1) {
        rep.owned_guns = tl.owned_guns;
        rep.halo_guns = k - tl.owned_guns;
      }
      if (l == patch_first && patch_first > 0) {
        task.start_distance_mm.resize(k);
        task.start_time_s.resize(k);
        for (Index q = 0; q < k; ++q) {
          task.start_distance_mm[q] = start_d[tl.gun_ids[q]];
          task.start_time_s[q] = start_t[tl.gun_ids[q]];
        }
        task.start_scale = start_scale;
      }
    }
    // Samples: the patch's own, then the overlap's.
    std::vector<Index> halo_samples;
    for (Index i = 0; i < m; ++i)
      if (problem_samples[i] && sample_owner[i] != p) halo_samples.push_back(i);
    task.owned_samples = static_cast<Index>(owned_samples.size());
    task.sample_ids = owned_samples;
    task.sample_ids.insert(task.sample_ids.end(), halo_samples.begin(), halo_samples.end());
    const Index ks = static_cast<Index>(task.sample_ids.size());
    task.sample_position.resize(ks, 3);
    task.sample_normal.resize(ks, 3);
    task.target_mm.resize(ks);
    task.background_mm.setZero(ks);
    task.interior.resize(static_cast<size_t>(ks));
    const std::vector<std::uint8_t>& finest_use = in_problem.back();
    const Points axes = -finest.direction;
    for (Index q = 0; q < ks; ++q) {
      const Index i = task.sample_ids[q];
      task.sample_position.row(q) = samples.points.position.row(i);
      task.sample_normal.row(q) = samples.points.normal.row(i);
      task.target_mm[q] = samples.target_mm[i];
      task.interior[q] = samples.interior[i];
      double b = 0;
      for (std::int64_t k = seen_by.back().offsets[i]; k < seen_by.back().offsets[i + 1]; ++k) {
        const Index j = seen_by.back().gun[k];
        if (finest_use[j]) continue;
        b += bg_t[j] * r.model->influence(samples.points.position.row(i).data(), samples.points.normal.row(i).data(),
                                          g0.row(j).data(), axes.row(j).data());
      }
      task.background_mm[q] = r.model->flow_rate() * b;
    }
    rep.owned_samples = task.owned_samples;
    rep.halo_samples = ks - task.owned_samples;
  }
  dr.decomposition_s = seconds_since(t_dec);

  // Dispatch.
  notice(progress, "patches");
  const auto t_patches = Clock::now();
  JobDescription job;
  job.job_id = dr.job_id;
  job.workpiece.vertices = r.mesh.vertices;
  job.workpiece.faces = r.mesh.faces;
  job.settings = settings_of(o, *r.model);
  job.patches = np;
  transport_.publish_job(job);
  dr.job_bytes = payload_bytes(job);
  for (const PatchTask& t : tasks) {
    transport_.publish_task(t);
    dr.patch[t.patch_id].task_bytes = payload_bytes(t);
  }
  bool first_assignment = true;
  JobStatus status;
  status.job_id = dr.job_id;
  status.state = JobState::kRunning;
  status.phase = "patches";
  status.patches_total = np;
  transport_.publish_status(status);

  std::vector<PatchState> state(static_cast<size_t>(np));
  std::vector<PatchResult> results(static_cast<size_t>(np));
  std::set<std::string> contributors;
  int done = 0;
  auto no_worker_since = Clock::now();
  bool had_workers = false;
  std::set<std::string> seen;
  while (done < np) {
    const std::vector<WorkerInfo> workers = transport_.workers();
    std::map<std::string, const WorkerInfo*> alive;
    for (const WorkerInfo& w : workers)
      if (w.alive && w.status.state != WorkerState::kStopping) alive[w.status.worker_id] = &w;
    for (const auto& [id, w] : alive)
      if (seen.insert(id).second) inform(progress, "worker seen", done, np, "worker " + id + " seen");
    // A patch whose worker is gone (or silent past the limit) goes back to the queue.
    std::set<std::string> busy;
    for (int p = 0; p < np; ++p) {
      PatchState& s = state[p];
      if (s.phase != PatchState::Phase::kAssigned) continue;
      const bool lost = !alive.count(s.worker);
      const bool late = options_.patch_timeout_s > 0 && seconds_since(s.assigned_at) > options_.patch_timeout_s;
      if (lost || late) {
        s.phase = PatchState::Phase::kPending;
        ++dr.reassignments;
        inform(progress, "patch reassigned", done, np,
               "patch " + std::to_string(p) + " taken back from worker " + s.worker +
                   (lost ? " (the worker is gone)" : " (no result within --patch-timeout)"));
      } else {
        busy.insert(s.worker);
      }
    }
    if (!had_workers && static_cast<int>(alive.size()) >= options_.min_workers) had_workers = true;
    if (alive.empty() || !had_workers) {
      if (seconds_since(no_worker_since) > options_.worker_wait_s) {
        transport_.end_job(dr.job_id);
        throw environment_error(had_workers ? "every worker was lost and none came back within " +
                                                  std::to_string(static_cast<int>(options_.worker_wait_s)) + " s"
                                            : "fewer than " + std::to_string(options_.min_workers) +
                                                  " worker(s) came within " +
                                                  std::to_string(static_cast<int>(options_.worker_wait_s)) + " s");
      }
    } else {
      no_worker_since = Clock::now();
      // Free workers (alive, holding nothing of ours) take the pending patches in order.
      auto w = alive.begin();
      for (int p = 0; p < np && w != alive.end(); ++p) {
        PatchState& s = state[p];
        if (s.phase != PatchState::Phase::kPending) continue;
        while (w != alive.end() && busy.count(w->first)) ++w;
        if (w == alive.end()) break;
        s.phase = PatchState::Phase::kAssigned;
        s.worker = w->first;
        ++s.attempt;
        s.assigned_at = Clock::now();
        transport_.publish_assignment({dr.job_id, p, s.worker, s.attempt});
        inform(progress, "patch assigned", done, np,
               "patch " + std::to_string(p) + " assigned to worker " + s.worker + " (attempt " +
                   std::to_string(s.attempt + 1) + ")");
        busy.insert(s.worker);
        if (first_assignment) dr.worker_wait_s = seconds_since(t_patches), first_assignment = false;
      }
    }
    std::optional<PatchResult> res = transport_.wait_result(std::chrono::milliseconds(200));
    if (!res) continue;
    if (res->job_id != dr.job_id || res->patch_id < 0 || res->patch_id >= np) continue;  // another job's
    PatchState& s = state[res->patch_id];
    if (s.phase == PatchState::Phase::kDone) {
      ++dr.duplicate_results;  // a late or second answer: the first one stands
      continue;
    }
    const PatchTask& task = tasks[res->patch_id];
    const PatchTask::Level& tf = task.levels.back();
    std::string bad;
    if (res->ok &&
        (!validate(*res, &bad, n, m) ||
         res->gun_ids != std::vector<Index>(tf.gun_ids.begin(), tf.gun_ids.begin() + tf.owned_guns) ||
         res->sample_ids != std::vector<Index>(task.sample_ids.begin(), task.sample_ids.begin() + task.owned_samples))) {
      res->ok = false;
      res->error = bad.empty() ? "the result does not match its patch's guns and samples" : bad;
    }
    if (!res->ok) {
      s.last_error = res->error;
      inform(progress, "patch failed", done, np,
             "patch " + std::to_string(res->patch_id) + " failed on worker " + res->worker_id + ": " + res->error);
      if (++s.failures >= kMaxAttempts) {
        transport_.end_job(dr.job_id);
        throw environment_error("patch " + std::to_string(res->patch_id) + " failed on " + std::to_string(kMaxAttempts) +
                                " attempts; last: " + s.last_error);
      }
      if (s.phase == PatchState::Phase::kAssigned && s.worker == res->worker_id) s.phase = PatchState::Phase::kPending;
      continue;
    }
    s.phase = PatchState::Phase::kDone;
    PatchReport& rep = dr.patch[res->patch_id];
    rep.worker = res->worker_id;
    rep.attempts = s.attempt + 1;
    rep.pairs = res->pairs;
    rep.solve_s = res->total_s;
    rep.round_trip_s = seconds_since(s.assigned_at);
    rep.objective = res->objective;
    rep.result_bytes = payload_bytes(*res);
    contributors.insert(res->worker_id);
    results[res->patch_id] = std::move(*res);
    ++done;
    status.patches_done = done;
    transport_.publish_status(status);
    if (progress) {
      char line[160];
      std::snprintf(line, sizeof line, " in %.2f s (%d of %d done)", rep.round_trip_s, done, np);
      progress({"patches", 0, np, 0, done, rep.objective, 0,
                "patch " + std::to_string(res->patch_id) + " done by worker " + res->worker_id + line});
    }
  }
  transport_.end_job(dr.job_id);
  dr.workers = static_cast<int>(contributors.size());
  dr.rejected_messages = transport_.rejected();
  dr.patches_s = seconds_since(t_patches);

  // Stitch: every gun takes its owner patch's values, every sample its owner's weight.
  Eigen::VectorXd d(n), t(n), w(m);
  for (const PatchResult& pr : results) {
    for (size_t q = 0; q < pr.gun_ids.size(); ++q) {
      d[pr.gun_ids[q]] = pr.distance_mm[static_cast<Index>(q)];
      t[pr.gun_ids[q]] = pr.time_s[static_cast<Index>(q)];
    }
    for (size_t q = 0; q < pr.sample_ids.size(); ++q) w[pr.sample_ids[q]] = pr.weight[static_cast<Index>(q)];
  }
  // One descent over all guns and samples reconciles the patch borders; with one patch there
  // is nothing to reconcile and the result is the local run's.
  const auto t_global = Clock::now();
  LevelReport global;
  global.level = nlev - 1;
  global.spacing_mm = finest.spacing_mm;
  global.guns = n;
  if (np > 1 && options_.global_iterations > 0) {
    notice(progress, "global descent");
    const PairSet pairs =
        compute_visibility(index, finest.base, finest.direction, d, vis, *setup.backend, &global.visibility, finest.interval);
    global.pairs = pairs.size();
    Objective obj(*r.model, samples.points.position, samples.points.normal, samples.target_mm, finest.base,
                  finest.direction, pairs, oo);
    obj.set_weights(w / w.mean());
    SolverOptions so = o.hierarchy().solver;
    so.max_iterations = options_.global_iterations;
    so.callback = [&](const IterationRecord& rec) {
      if (progress) progress({"global descent", nlev - 1, nlev, 0, rec.iteration, rec.terms.z, 0});
      return true;
    };
    Bounds bounds{o.distance_min_mm, o.distance_max_mm, {}, {}, {}};
    if (finest.interval.size() == n) bounds.d_lo = finest.interval.lo_mm, bounds.d_hi = finest.interval.hi_mm;
    global.solve = minimise(obj, d, t, bounds, so);
    dr.global = global.solve;
    // The patches' weights came from patch-local residuals; rounds on the whole workpiece
    // (as the local run ends) reweight the samples along the borders too.
    if (options_.global_wls_rounds > 0) {
      HierarchyOptions h = o.hierarchy();
      h.wls_max_iterations = options_.global_iterations;
      const WlsOutcome wls = weighted_rounds(
          obj, d, t, samples.interior, obj.weights(), global.solve, options_.global_wls_rounds, h, bounds,
          [&](int round, const IterationRecord& rec) {
            if (progress) progress({"global wls", nlev - 1, nlev, round, rec.iteration, rec.terms.z, 0});
            return true;
          });
      dr.global_wls = wls.rounds;
      dr.global_kept_round = wls.kept_round;
    }
  }
  global.seconds = seconds_since(t_global);
  dr.global_descent_s = global.seconds;
  r.hierarchy.levels.clear();
  if (patch_first) r.hierarchy.levels.push_back(dr.coarse);
  r.hierarchy.levels.push_back(global);
  r.guns = GunState{finest.base, finest.direction, d, t, finest.interval};
  r.on_strip = finest.on_strip;
  r.timings_s.emplace_back("decomposition", dr.decomposition_s);
  r.timings_s.emplace_back("patches", dr.patches_s);
  r.timings_s.emplace_back("global descent", dr.global_descent_s);
  finish_plan(r, *setup.backend, progress);

  // Per-patch errors and the seam band, on the final coating.
  for (int p = 0; p < np; ++p) {
    std::vector<std::uint8_t> mine(static_cast<size_t>(m));
    for (Index i = 0; i < m; ++i) mine[i] = sample_owner[i] == p;
    dr.patch[p].owned = error_stats(r.samples.rel_error, mine);
  }
  std::vector<std::uint8_t> band = near_other_owner(samples.points.position, sample_owner, o.footprint_radius_mm());
  for (Index i = 0; i < m; ++i) band[i] = band[i] && samples.interior[i];
  dr.seam_band = error_stats(r.samples.rel_error, band);
  dr.sample_patch = sample_owner;
  dr.sample_seam_band = band;
  status.state = JobState::kSucceeded;
  status.phase = "done";
  status.objective = global.solve.final.z;
  transport_.publish_status(status);
  return std::move(r);
}

}  // namespace sprayplan::dist
