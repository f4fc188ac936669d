// The coordinator and workers over the in-process transport: the same code that runs over
// Fast DDS (tests/test_dds_*.cpp and the multi-process tests).
#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include "sprayplan/dist/coordinator.h"
#include "sprayplan/dist/in_process_transport.h"
#include "sprayplan/dist/worker.h"
#include "sprayplan/error.h"
#include "sprayplan/shapes.h"

namespace sprayplan::dist {
namespace {

PlanOptions small_options() {
  PlanOptions o;
  o.sample_spacing_mm = 6;
  o.gun_spacing_mm = 6;
  o.levels = 2;
  o.max_iterations = 60;
  o.wls_rounds = 1;
  o.wls_max_iterations = 30;
  o.dense_factor = 0;
  o.turk_iterations = 20;
  return o;
}

Mesh small_plane() {
  ShapeOptions so;
  so.edge_length_mm = 5;
  Mesh m = generate_shape(Shape::kPlane, so);
  m.vertices.leftCols(2) *= 0.6;  // 120 × 120 mm
  return m;
}

/// Workers on threads over one hub; `kill_first_on_assignment` kills worker 0 when its first
/// assignment arrives (a SIGKILL in the middle of a patch, as the coordinator sees it).
struct Cluster {
  std::shared_ptr<InProcessHub> hub = InProcessHub::create();
  std::vector<std::unique_ptr<WorkerTransport>> endpoints;
  std::vector<std::unique_ptr<Worker>> workers;
  std::vector<std::thread> threads;

  void add_worker(const std::string& id, std::function<void(bool, const std::string&)> log = {}) {
    endpoints.push_back(hub->worker(id));
    WorkerOptions wo;
    wo.worker_id = id;
    wo.threads = 1;
    wo.status_period_s = 0.05;
    wo.log = std::move(log);
    workers.push_back(std::make_unique<Worker>(*endpoints.back(), wo));
    Worker* w = workers.back().get();
    threads.emplace_back([w] { w->run(); });
  }
  ~Cluster() {
    for (auto& w : workers) w->stop();
    for (auto& t : threads) t.join();
  }
};

/// A coordinator transport that doubles every result and lets a test tamper with them.
class Meddler final : public CoordinatorTransport {
 public:
  explicit Meddler(std::unique_ptr<CoordinatorTransport> inner) : inner_(std::move(inner)) {}
  void publish_job(const JobDescription& j) override { inner_->publish_job(j); }
  void publish_task(const PatchTask& t) override { inner_->publish_task(t); }
  void publish_assignment(const Assignment& a) override {
    ++assignments;
    inner_->publish_assignment(a);
  }
  void publish_status(const JobStatus& s) override { inner_->publish_status(s); }
  std::vector<WorkerInfo> workers() override { return inner_->workers(); }
  std::optional<PatchResult> wait_result(std::chrono::milliseconds timeout) override {
    if (!pending_.empty()) {
      PatchResult r = pending_.back();
      pending_.pop_back();
      return r;
    }
    std::optional<PatchResult> r = inner_->wait_result(timeout);
    if (r) {
      PatchResult twin = *r;
      if (corrupt_first && !corrupted_) {
        // An answer for the right patch that does not fit it: must be refused, the true one kept.
        corrupted_ = true;
        PatchResult bad = *r;
        bad.gun_ids.pop_back();
        bad.distance_mm.conservativeResize(bad.distance_mm.size() - 1);
        bad.time_s.conservativeResize(bad.time_s.size() - 1);
        pending_.push_back(twin);
        return bad;
      }
      pending_.push_back(twin);  // the same answer again, after it: a duplicate
    }
    return r;
  }
  void end_job(const std::string& id) override { inner_->end_job(id); }
  std::int64_t rejected() const override { return inner_->rejected(); }
  int assignments = 0;
  bool corrupt_first = false;

 private:
  std::unique_ptr<CoordinatorTransport> inner_;
  std::vector<PatchResult> pending_;
  bool corrupted_ = false;
};

/// The options cut into `patches` patches for `workers` in-process workers.
PlanOptions cut(PlanOptions o, int patches, int workers = 0) {
  o.distribution.patches = patches;
  o.distribution.workers = workers;
  return o;
}

TEST(Distribution, OnePatchIsTheLocalRun) {
  // With Gauss–Newton too: its settings, the coarse level's polish and the rounds' solver travel
  // to the worker, and the coordinator's coarse level is solved as the local run solves it.
  for (const SolverKind kind : {SolverKind::kLbfgsb, SolverKind::kGaussNewton}) {
    PlanOptions o = small_options();
    o.solver = kind;
    // Patch solves keep the weighted rounds by the paper's rule (docs/solvers.md): the local run
    // must too, or the two keep different rounds where the judge set and the samples disagree.
    o.wls_judge_factor = 0;
    const PlanResult local = plan(small_plane(), o);
    const DistributedResult dist = run_in_process(small_plane(), cut(o, 1, 1), {});
    EXPECT_EQ(dist.guns.distance_mm, local.guns.distance_mm) << solver_name(kind);  // bit for bit
    EXPECT_EQ(dist.guns.time_s, local.guns.time_s) << solver_name(kind);
    EXPECT_EQ(dist.samples.thickness_mm, local.samples.thickness_mm) << solver_name(kind);
    EXPECT_EQ(dist.distribution.patches, 1);
    EXPECT_EQ(dist.distribution.patch.size(), 1u);
    if (kind == SolverKind::kGaussNewton) {
      EXPECT_GT(local.hierarchy.jacobian_pair_passes, 0);
      EXPECT_GT(local.hierarchy.levels.front().polish.iterations, 0);
    }
  }
}

TEST(Distribution, QualityDoesNotDependOnTheCut) {
  const PlanOptions o = small_options();
  const PlanResult one = plan(small_plane(), o);
  for (int p : {2, 4}) {
    const DistributedResult r = run_in_process(small_plane(), cut(o, p, 2), {});
    const DistributionReport& d = r.distribution;
    ASSERT_EQ(d.patch.size(), static_cast<size_t>(p));
    for (const PatchReport& pr : d.patch) {
      EXPECT_GT(pr.owned_guns, 0);
      EXPECT_GT(pr.halo_guns, 0);
      EXPECT_GT(pr.halo_samples, 0);
    }
    EXPECT_EQ(d.workers, 2);
    EXPECT_EQ(d.global.iterations > 0, true);
    // Small part, few iterations: looser than the B-pillar's 5 % / 10 % (bench/compare_runs.py).
    EXPECT_LT(r.samples.all.mean_abs_rel_error, 1.15 * one.samples.all.mean_abs_rel_error) << p;
    EXPECT_LT(r.samples.inner.max_abs_rel_error, 1.5 * one.samples.inner.max_abs_rel_error) << p;
    // No seam: the single-patch run's errors in the same band are the yardstick.
    std::vector<std::uint8_t> band = d.sample_seam_band;
    ASSERT_EQ(band.size(), static_cast<size_t>(one.samples.points.size()));
    ASSERT_GT(std::count(band.begin(), band.end(), 1), 0);
    const ErrorStats mine = error_stats(r.samples.rel_error, band), theirs = error_stats(one.samples.rel_error, band);
    EXPECT_LT(mine.mean_abs_rel_error, 1.2 * theirs.mean_abs_rel_error) << p;
  }
}

TEST(Distribution, TheSeamReconciliationMovesOnlyTheGunsAroundTheBorders) {
  PlanOptions o = cut(small_options(), 2, 2);
  PlanOptions stitched_only = o;
  stitched_only.distribution.global_iterations = 0;
  o.distribution.reconcile = "seam";
  const DistributedResult s = run_in_process(small_plane(), stitched_only, {});
  const DistributedResult r = run_in_process(small_plane(), o, {});
  const Index n = r.guns.size();
  ASSERT_EQ(s.guns.size(), n);
  EXPECT_GT(r.distribution.reconciled_guns, 0);
  EXPECT_LT(r.distribution.reconciled_guns, n);
  // (on a part this small, two rings of guns around the border reach every sample)
  EXPECT_LE(r.distribution.reconciled_samples, r.samples.points.size());
  Index moved = 0;
  for (Index j = 0; j < n; ++j)
    moved += r.guns.time_s[j] != s.guns.time_s[j] || r.guns.distance_mm[j] != s.guns.distance_mm[j];
  EXPECT_GT(moved, 0);
  EXPECT_LE(moved, r.distribution.reconciled_guns);  // the others keep their patch's values, to the bit
  // The descent lowers the error where the patches meet.
  EXPECT_LT(r.distribution.seam_band.mean_abs_rel_error, s.distribution.seam_band.mean_abs_rel_error);
}

TEST(Distribution, AKilledWorkersPatchGoesToAnotherAndTheResultIsTheSame) {
  const PlanOptions o = cut(small_options(), 2, 2);
  CoordinatorOptions co;
  const DistributedResult reference = run_in_process(small_plane(), o, co);

  Cluster c;
  auto side = c.hub->coordinator();
  // Worker "doomed" is killed as soon as it is handed a patch, before it can answer.
  std::atomic<bool> stop{false};
  std::thread assassin([&] {
    auto probe = c.hub->coordinator();
    while (!stop) {
      for (const WorkerInfo& w : probe->workers())
        if (w.status.worker_id == "doomed" && w.status.state == WorkerState::kBusy) c.hub->kill("doomed");
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  c.add_worker("doomed");
  c.add_worker("steady");
  co.min_workers = 2;
  co.transport_name = "in-process";
  const DistributedResult r = Coordinator(*side, co).run(small_plane(), o);
  stop = true;
  assassin.join();
  EXPECT_GE(r.distribution.reassignments, 1);
  for (const PatchReport& p : r.distribution.patch) EXPECT_EQ(p.worker, "steady");
  // Each patch's solve depends on nothing but the patch: the same cover.
  EXPECT_EQ(r.guns.distance_mm, reference.guns.distance_mm);
  EXPECT_EQ(r.guns.time_s, reference.guns.time_s);
}

TEST(Distribution, DuplicateAndMismatchedResultsChangeNothing) {
  const PlanOptions o = cut(small_options(), 3, 2);
  CoordinatorOptions co;
  const DistributedResult reference = run_in_process(small_plane(), o, co);
  Cluster c;
  Meddler meddler(c.hub->coordinator());
  meddler.corrupt_first = true;
  c.add_worker("a");
  c.add_worker("b");
  co.min_workers = 2;
  const DistributedResult r = Coordinator(meddler, co).run(small_plane(), o);
  EXPECT_GE(r.distribution.duplicate_results, 1);
  EXPECT_EQ(r.guns.distance_mm, reference.guns.distance_mm);
  EXPECT_EQ(r.guns.time_s, reference.guns.time_s);
  // The mismatched answer was refused and its patch solved again.
  EXPECT_GE(meddler.assignments, 3);
}

TEST(Distribution, AWorkerThatComesLateStillGetsWork) {
  const PlanOptions o = cut(small_options(), 2, 2);
  Cluster c;
  auto side = c.hub->coordinator();
  CoordinatorOptions co;
  co.min_workers = 1;
  co.worker_wait_s = 20;
  std::thread late([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // after the job and tasks went out
    c.add_worker("late");
  });
  const DistributedResult r = Coordinator(*side, co).run(small_plane(), o);
  late.join();
  for (const PatchReport& p : r.distribution.patch) EXPECT_EQ(p.worker, "late");
}

TEST(Distribution, AWorkerLogsEachPatchItTakesAndSolves) {
  // `sprayplan worker --log-level info`: one journal line per patch taken and per patch solved.
  const PlanOptions o = cut(small_options(), 2, 2);
  Cluster c;
  std::mutex m;
  std::vector<std::pair<bool, std::string>> lines;
  c.add_worker("w", [&](bool warning, const std::string& line) {
    std::lock_guard<std::mutex> lock(m);
    lines.emplace_back(warning, line);
  });
  auto side = c.hub->coordinator();
  CoordinatorOptions co;
  co.job_id = "logged";
  const DistributedResult r = Coordinator(*side, co).run(small_plane(), o);
  ASSERT_EQ(r.distribution.patch.size(), 2u);
  std::lock_guard<std::mutex> lock(m);
  ASSERT_EQ(lines.size(), 4u);
  for (int p = 0; p < 2; ++p) {
    int taken = 0, solved = 0;
    const std::string what = "patch " + std::to_string(p) + " of job logged";
    for (const auto& [warning, line] : lines) {
      EXPECT_FALSE(warning) << line;
      if (line.rfind(what, 0) != 0) continue;
      taken += line.find(" taken (attempt 1)") != std::string::npos;
      solved += line.find(" solved in ") != std::string::npos && line.find(" pairs)") != std::string::npos;
    }
    EXPECT_EQ(taken, 1) << what;
    EXPECT_EQ(solved, 1) << what;
  }
}

TEST(Distribution, NoWorkerIsAnEnvironmentError) {
  auto hub = InProcessHub::create();
  auto side = hub->coordinator();
  CoordinatorOptions co;
  co.worker_wait_s = 0.5;
  try {
    Coordinator(*side, co).run(small_plane(), cut(small_options(), 2));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kEnvironment);
    EXPECT_NE(std::string(e.what()).find("worker"), std::string::npos);
  }
}

// Red team: the same job id reused with other content (another opening angle) was served from
// the workers' cache of the first job and gave a wrong cover with exit 0.
TEST(Distribution, TheSameJobIdWithOtherContentIsAnotherJob) {
  PlanOptions o = cut(small_options(), 2, 2);
  PlanOptions wide = o;
  wide.deposition.opening_angle_deg = 25;
  CoordinatorOptions co;
  const DistributedResult reference = run_in_process(small_plane(), wide, co);
  Cluster c;  // the same workers serve both jobs
  c.add_worker("a");
  c.add_worker("b");
  co.job_id = "reused";
  co.min_workers = 2;
  auto side = c.hub->coordinator();
  const DistributedResult first = Coordinator(*side, co).run(small_plane(), o);
  const DistributedResult second = Coordinator(*side, co).run(small_plane(), wide);
  EXPECT_EQ(first.distribution.job_id, "reused");
  EXPECT_EQ(second.distribution.job_id, "reused");
  EXPECT_NE(first.distribution.job_key, second.distribution.job_key);
  EXPECT_EQ(second.distribution.job_key.rfind("reused~", 0), 0u) << second.distribution.job_key;
  // Eigen's == and != need equal sizes (an assertion, and out-of-bounds reads under NDEBUG).
  ASSERT_EQ(second.guns.time_s.size(), reference.guns.time_s.size());
  EXPECT_EQ(second.guns.distance_mm, reference.guns.distance_mm);
  EXPECT_EQ(second.guns.time_s, reference.guns.time_s);
  // The wider cone gives other guns: another count, or other times.
  EXPECT_FALSE(first.guns.time_s.size() == second.guns.time_s.size() && first.guns.time_s == second.guns.time_s);
}

TEST(Distribution, FinishedPatchesAreReusedAndOnlyTheRestIsSolved) {
  const PlanOptions o = cut(small_options(), 4, 2);
  CoordinatorOptions co;
  co.job_id = "resume";
  std::map<int, PatchResult> done;
  co.on_patch_done = [&](const PatchResult& r) { done[r.patch_id] = r; };
  const DistributedResult full = run_in_process(small_plane(), o, co);
  ASSERT_EQ(done.size(), 4u);
  co.on_patch_done = {};
  // As after a crash with patches 1 and 3 journaled.
  co.reuse = {{1, done[1]}, {3, done[3]}};
  Cluster c;
  c.add_worker("a");
  Meddler counting(c.hub->coordinator());
  const DistributedResult resumed = Coordinator(counting, co).run(small_plane(), o);
  EXPECT_EQ(resumed.distribution.patches_reused, 2);
  EXPECT_EQ(counting.assignments, 2);  // only patches 0 and 2 were solved again
  EXPECT_EQ(resumed.guns.distance_mm, full.guns.distance_mm);
  EXPECT_EQ(resumed.guns.time_s, full.guns.time_s);
  // A journaled result of other content (another opening angle) is not this job's: solved anew.
  PlanOptions wide = o;
  wide.deposition.opening_angle_deg = 25;
  const DistributedResult other = Coordinator(*c.hub->coordinator(), co).run(small_plane(), wide);
  EXPECT_EQ(other.distribution.patches_reused, 0);
}

TEST(Distribution, CancelEndsTheJobAndWithdrawsItsData) {
  const PlanOptions o = cut(small_options(), 3, 2);
  Cluster c;
  c.add_worker("a");
  auto side = c.hub->coordinator();
  CoordinatorOptions co;
  co.job_id = "cancel-me";
  int results = 0;
  std::string wire_id;
  co.on_patch_done = [&](const PatchResult& res) { ++results, wire_id = res.job_id; };
  co.cancelled = [&] { return results >= 1; };
  EXPECT_THROW(Coordinator(*side, co).run(small_plane(), o), JobCancelled);
  EXPECT_EQ(results, 1);
  // The worker side sees the job ended and its data gone: a late assignment for it is stale.
  auto probe = c.hub->worker("probe");
  EXPECT_TRUE(probe->job_ended(wire_id)) << wire_id;
  EXPECT_EQ(probe->job(wire_id), nullptr);
}

// Red team: a participant that announces itself as an idle worker and never answers held its
// patch forever under the default --patch-timeout 0.
TEST(Distribution, AnIdleWorkerThatNeverAnswersIsPassedOver) {
  const PlanOptions o = cut(small_options(), 2, 2);
  Cluster c;
  auto deaf = c.hub->worker("a-deaf");  // sorts first: it is offered the first patch
  WorkerStatus st;
  st.worker_id = "a-deaf";
  deaf->publish_status(st);
  c.add_worker("b-real");
  CoordinatorOptions co;
  co.min_workers = 2;
  co.ack_timeout_s = 0.5;
  co.worker_wait_s = 20;
  const DistributedResult r = Coordinator(*c.hub->coordinator(), co).run(small_plane(), o);
  for (const PatchReport& p : r.distribution.patch) EXPECT_EQ(p.worker, "b-real");
  EXPECT_GE(r.distribution.reassignments, 1);
}

TEST(Distribution, MessagesAreValidated) {
  PatchTask t;
  t.job_id = "j";
  std::string why;
  EXPECT_FALSE(validate(t, &why));  // no levels
  t.levels.resize(1);
  t.levels[0].spacing_mm = 5;
  EXPECT_TRUE(validate(t, &why)) << why;
  t.sample_ids = {0, 1};
  EXPECT_FALSE(validate(t, &why));  // arrays of different lengths
  PatchResult r;
  r.job_id = "j";
  r.worker_id = "w";
  r.gun_ids = {3};
  r.distance_mm = Eigen::VectorXd::Constant(1, std::nan(""));
  r.time_s = Eigen::VectorXd::Constant(1, 0.1);
  EXPECT_FALSE(validate(r, &why));
  EXPECT_NE(why.find("non-finite"), std::string::npos);
  r.distance_mm[0] = 50;
  EXPECT_TRUE(validate(r, &why, 10, 10));
  EXPECT_FALSE(validate(r, &why, 2, 10));  // gun id out of range
}

}  // namespace
}  // namespace sprayplan::dist
