// The patch scheduler (coordinator/include/sprayplan/dist/scheduler.h) driven by a fake clock:
// no transport, no threads, no sleeps. Each test is one of the faults the red team found on the
// coordinator of issue 9 (item 8), or one of the rules they rest on.
#include <gtest/gtest.h>

#include "sprayplan/dist/scheduler.h"

namespace sprayplan::dist {
namespace {

using std::chrono::milliseconds;

struct Fixture {
  Clock::time_point t0 = Clock::time_point{} + std::chrono::hours(1);
  Clock::time_point now = t0;
  std::map<std::string, WorkerInfo> workers;

  void advance(double s) { now += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)); }
  void idle(const std::string& id) {
    WorkerInfo& w = workers[id];
    w.status.worker_id = id;
    w.status.state = WorkerState::kIdle;
    w.status.job_id.clear();
    w.status.patch_id = -1;
    w.alive = true;
  }
  void busy(const std::string& id, const std::string& job, int patch) {
    idle(id);
    workers[id].status.state = WorkerState::kBusy;
    workers[id].status.job_id = job;
    workers[id].status.patch_id = patch;
  }
  void lose(const std::string& id) { workers[id].alive = false; }
  std::vector<WorkerInfo> seen() const {
    std::vector<WorkerInfo> out;
    for (const auto& [id, w] : workers) out.push_back(w);
    return out;
  }
  /// The worker acknowledges every assignment it gets (reports itself busy on the patch).
  void ack(const std::vector<Assignment>& as) {
    for (const Assignment& a : as) busy(a.worker_id, a.job_id, a.patch_id);
  }
};

PatchResult result(const std::string& job, int patch, const std::string& worker, bool ok = true) {
  PatchResult r;
  r.job_id = job;
  r.patch_id = patch;
  r.worker_id = worker;
  r.ok = ok;
  if (!ok) r.error = "solver blew up";
  return r;
}

TEST(Scheduler, PoliciesAreValidated) {
  SchedulerPolicy p;
  std::string why;
  EXPECT_TRUE(p.validate(&why));
  p.ack_timeout_s = 0;
  EXPECT_FALSE(p.validate(&why));
  EXPECT_NE(why.find("ack_timeout_s"), std::string::npos) << why;
  p = {};
  p.min_workers = 0;
  EXPECT_FALSE(p.validate(&why));
  EXPECT_NE(why.find("min_workers"), std::string::npos) << why;
}

TEST(Scheduler, AssignsPendingPatchesToFreeWorkersInOrderAndFinishes) {
  Fixture f;
  PatchScheduler s("j", 3, {}, f.now);
  f.idle("a");
  f.idle("b");
  auto as = s.step(f.seen(), f.now);
  ASSERT_EQ(as.size(), 2u);
  EXPECT_EQ(as[0].patch_id, 0);
  EXPECT_EQ(as[0].worker_id, "a");
  EXPECT_EQ(as[1].patch_id, 1);
  EXPECT_EQ(as[1].worker_id, "b");
  EXPECT_EQ(as[0].attempt, 0);
  f.ack(as);
  EXPECT_TRUE(s.step(f.seen(), f.now).empty());  // nobody is free
  f.advance(1);
  EXPECT_EQ(s.on_result(result("j", 1, "b"), true, f.now), PatchScheduler::Verdict::kAccepted);
  f.idle("b");
  as = s.step(f.seen(), f.now);
  ASSERT_EQ(as.size(), 1u);
  EXPECT_EQ(as[0].patch_id, 2);
  EXPECT_EQ(as[0].worker_id, "b");
  f.ack(as);
  EXPECT_EQ(s.on_result(result("j", 0, "a"), true, f.now), PatchScheduler::Verdict::kAccepted);
  EXPECT_EQ(s.on_result(result("j", 2, "b"), true, f.now), PatchScheduler::Verdict::kAccepted);
  EXPECT_TRUE(s.finished());
  EXPECT_EQ(s.done(), 3);
  EXPECT_EQ(s.reassignments(), 0);
  EXPECT_EQ(s.on_result(result("j", 2, "a"), true, f.now), PatchScheduler::Verdict::kDuplicate);
  EXPECT_EQ(s.duplicates(), 1);
  EXPECT_EQ(s.on_result(result("other", 0, "a"), true, f.now), PatchScheduler::Verdict::kIgnored);
}

TEST(Scheduler, WaitsForMinWorkersThenFailsWithOneLine) {
  Fixture f;
  SchedulerPolicy p;
  p.min_workers = 2;
  p.worker_wait_s = 30;
  PatchScheduler s("j", 2, p, f.now);
  f.idle("a");
  EXPECT_TRUE(s.step(f.seen(), f.now).empty());  // one is not enough to start
  f.advance(29);
  EXPECT_TRUE(s.step(f.seen(), f.now).empty());
  EXPECT_FALSE(s.failed());
  f.advance(2);
  s.step(f.seen(), f.now);
  ASSERT_TRUE(s.failed());
  EXPECT_EQ(s.failure(), "fewer than 2 worker(s) came within 30 s");
}

// Red team: both workers SIGSTOP'd for 5 s; they came back and delivered, but the coordinator
// gave up because it never counted them alive again.
TEST(Scheduler, WorkersThatWereStoppedAndCameBackFinishTheJob) {
  Fixture f;
  SchedulerPolicy p;
  p.worker_wait_s = 30;
  PatchScheduler s("j", 4, p, f.now);
  f.idle("a");
  f.idle("b");
  auto first = s.step(f.seen(), f.now);
  ASSERT_EQ(first.size(), 2u);
  f.ack(first);
  s.step(f.seen(), f.now);
  f.advance(0.5);
  f.lose("a");
  f.lose("b");  // SIGSTOP: liveliness lost
  EXPECT_TRUE(s.step(f.seen(), f.now).empty());
  EXPECT_EQ(s.reassignments(), 2);  // both patches back in the queue
  f.advance(5);
  // SIGCONT: alive again, still on their patches; neither gets a second one while solving.
  f.busy("a", "j", 0);
  f.busy("b", "j", 1);
  EXPECT_TRUE(s.step(f.seen(), f.now).empty());
  EXPECT_EQ(s.on_result(result("j", 0, "a"), true, f.now), PatchScheduler::Verdict::kAccepted);
  EXPECT_EQ(s.on_result(result("j", 1, "b"), true, f.now), PatchScheduler::Verdict::kAccepted);
  f.idle("a");
  f.idle("b");
  auto next = s.step(f.seen(), f.now);
  ASSERT_EQ(next.size(), 2u);
  EXPECT_EQ(next[0].patch_id, 2);
  EXPECT_EQ(next[1].patch_id, 3);
  f.ack(next);
  f.advance(40);  // far past worker_wait_s: only the absence of workers counts, not time
  s.step(f.seen(), f.now);
  EXPECT_FALSE(s.failed());
  s.on_result(result("j", 2, "a"), true, f.now);
  s.on_result(result("j", 3, "b"), true, f.now);
  EXPECT_TRUE(s.finished());
}

// Red team: a worker that lost liveliness briefly and came back was never assigned again.
TEST(Scheduler, AWorkerBackFromALostLivelinessIsAssignedAgain) {
  Fixture f;
  PatchScheduler s("j", 3, {}, f.now);
  f.idle("a");
  f.idle("b");
  f.ack(s.step(f.seen(), f.now));
  f.lose("a");
  const auto re = s.step(f.seen(), f.now);
  EXPECT_TRUE(re.empty());  // b still holds patch 1
  EXPECT_EQ(s.patches()[0].phase, PatchScheduler::Phase::kPending);
  f.idle("a");  // back, idle (it dropped the patch)
  auto as = s.step(f.seen(), f.now);
  ASSERT_EQ(as.size(), 1u);
  EXPECT_EQ(as[0].worker_id, "a");
  EXPECT_EQ(as[0].patch_id, 0);
  EXPECT_EQ(as[0].attempt, 1);  // a newer attempt supersedes the old assignment
}

// Red team: a participant that announces itself idle and never answers held its patch forever.
TEST(Scheduler, AnUnacknowledgedAssignmentGoesBackAndTheSilentWorkerIsPassedOver) {
  Fixture f;
  SchedulerPolicy p;
  p.ack_timeout_s = 10;
  p.worker_wait_s = 60;
  PatchScheduler s("j", 2, p, f.now);
  f.idle("deaf");
  f.idle("good");
  auto as = s.step(f.seen(), f.now);
  ASSERT_EQ(as.size(), 2u);
  ASSERT_EQ(as[0].worker_id, "deaf");
  f.busy("good", "j", 1);  // only "good" acknowledges
  f.advance(9);
  EXPECT_TRUE(s.step(f.seen(), f.now).empty());
  f.advance(2);
  EXPECT_TRUE(s.step(f.seen(), f.now).empty());  // patch 0 is back, but "good" is busy
  EXPECT_EQ(s.patches()[0].phase, PatchScheduler::Phase::kPending);
  EXPECT_EQ(s.passed_over().count("deaf"), 1u);
  s.on_result(result("j", 1, "good"), true, f.now);
  f.idle("good");
  as = s.step(f.seen(), f.now);
  ASSERT_EQ(as.size(), 1u);
  EXPECT_EQ(as[0].worker_id, "good");  // never "deaf" again
  EXPECT_EQ(as[0].patch_id, 0);
}

TEST(Scheduler, OnlyDeafWorkersFailTheJobAfterTheWorkerWait) {
  Fixture f;
  SchedulerPolicy p;
  p.ack_timeout_s = 5;
  p.worker_wait_s = 20;
  PatchScheduler s("j", 1, p, f.now);
  f.idle("deaf");
  ASSERT_EQ(s.step(f.seen(), f.now).size(), 1u);
  for (int k = 0; k < 30 && !s.failed(); ++k) {
    f.advance(1);
    s.step(f.seen(), f.now);
  }
  ASSERT_TRUE(s.failed());
  EXPECT_NE(s.failure().find("passed over for not acknowledging"), std::string::npos) << s.failure();
  // 5 s to pass it over, then 20 s without a usable worker.
  EXPECT_GE(std::chrono::duration<double>(f.now - f.t0).count(), 25);
  EXPECT_LE(std::chrono::duration<double>(f.now - f.t0).count(), 27);
}

TEST(Scheduler, APassedOverWorkerThatShowsItselfBusyHereIsUsableAgain) {
  Fixture f;
  SchedulerPolicy p;
  p.ack_timeout_s = 2;
  PatchScheduler s("j", 2, p, f.now);
  f.idle("slow");
  ASSERT_EQ(s.step(f.seen(), f.now).size(), 1u);
  f.advance(3);
  s.step(f.seen(), f.now);
  ASSERT_EQ(s.passed_over().count("slow"), 1u);
  f.busy("slow", "j", 0);  // it was slow, not deaf
  s.step(f.seen(), f.now);
  EXPECT_EQ(s.passed_over().count("slow"), 0u);
}

TEST(Scheduler, PatchTimeoutBoundsAnAcknowledgedSolve) {
  Fixture f;
  SchedulerPolicy p;
  p.patch_timeout_s = 100;
  p.ack_timeout_s = 1;
  PatchScheduler s("j", 1, p, f.now);
  f.idle("a");
  f.advance(0);
  f.ack(s.step(f.seen(), f.now));
  f.advance(0.5);
  s.step(f.seen(), f.now);  // acknowledged now: the solve's clock starts here
  f.advance(99);
  s.step(f.seen(), f.now);
  EXPECT_EQ(s.patches()[0].phase, PatchScheduler::Phase::kAssigned);
  f.advance(2);
  s.step(f.seen(), f.now);
  EXPECT_EQ(s.reassignments(), 1);
}

TEST(Scheduler, FailedResultsAreRetriedThenFailTheJob) {
  Fixture f;
  PatchScheduler s("j", 1, {}, f.now);
  f.idle("a");
  for (int attempt = 0; attempt < 3; ++attempt) {
    auto as = s.step(f.seen(), f.now);
    ASSERT_EQ(as.size(), 1u) << attempt;
    EXPECT_EQ(as[0].attempt, attempt);
    f.ack(as);
    EXPECT_EQ(s.on_result(result("j", 0, "a", false), true, f.now), PatchScheduler::Verdict::kRetry);
    f.idle("a");
  }
  ASSERT_TRUE(s.failed());
  EXPECT_EQ(s.failure(), "patch 0 failed on 3 attempts; last: solver blew up");
  // A result that does not match its task counts as a failure too.
  PatchScheduler t("j", 1, {}, f.now);
  f.ack(t.step(f.seen(), f.now));
  EXPECT_EQ(t.on_result(result("j", 0, "a"), false, f.now), PatchScheduler::Verdict::kRetry);
  EXPECT_EQ(t.patches()[0].failures, 1);
  EXPECT_EQ(t.patches()[0].last_error, "the result does not match its patch's guns and samples");
}

TEST(Scheduler, ALateResultOfAnEarlierAttemptStillCounts) {
  Fixture f;
  PatchScheduler s("j", 1, {}, f.now);
  f.idle("a");
  f.idle("b");
  f.ack(s.step(f.seen(), f.now));  // a gets it
  f.lose("a");
  auto as = s.step(f.seen(), f.now);
  ASSERT_EQ(as.size(), 1u);
  EXPECT_EQ(as[0].worker_id, "b");
  EXPECT_EQ(s.on_result(result("j", 0, "a"), true, f.now), PatchScheduler::Verdict::kAccepted);
  EXPECT_EQ(s.on_result(result("j", 0, "b"), true, f.now), PatchScheduler::Verdict::kDuplicate);
}

TEST(Scheduler, ReusedPatchesAreNeverAssignedAndCancelStopsEverything) {
  Fixture f;
  PatchScheduler s("j", 3, {}, f.now);
  s.mark_reused(0);
  s.mark_reused(2);
  EXPECT_EQ(s.reused(), 2);
  f.idle("a");
  f.idle("b");
  auto as = s.step(f.seen(), f.now);
  ASSERT_EQ(as.size(), 1u);
  EXPECT_EQ(as[0].patch_id, 1);
  s.cancel();
  EXPECT_TRUE(s.cancelled());
  EXPECT_TRUE(s.step(f.seen(), f.now).empty());
  EXPECT_EQ(s.on_result(result("j", 1, "a"), true, f.now), PatchScheduler::Verdict::kIgnored);
  EXPECT_FALSE(s.finished());
}

TEST(Scheduler, AStoppingWorkerGetsNothingAndItsPatchGoesBack) {
  Fixture f;
  PatchScheduler s("j", 1, {}, f.now);
  f.idle("a");
  f.ack(s.step(f.seen(), f.now));
  f.workers["a"].status.state = WorkerState::kStopping;
  f.idle("b");
  auto as = s.step(f.seen(), f.now);
  ASSERT_EQ(as.size(), 1u);
  EXPECT_EQ(as[0].worker_id, "b");
}

}  // namespace
}  // namespace sprayplan::dist
