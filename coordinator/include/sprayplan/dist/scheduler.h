#pragma once
// The patch scheduler of one distributed job: which patch goes to which worker, when a patch
// goes back to the queue, when the job is over or has failed. A state machine and nothing else:
// the caller feeds it the workers it sees, the results that arrive and the time, and publishes
// the assignments it returns. No transport and no clock of its own, so every rule below is
// tested with a fake clock and no sleeps (tests/test_scheduler.cpp).
//
// The rules, and the fault each one answers:
// - A worker is usable when it is alive, not stopping and not passed over. A worker that lost
//   its liveliness and comes back (a SIGSTOP, a network hiccup) is usable again at once; its
//   earlier patch went back to the queue when it was lost, and its late result for it is still
//   taken if the patch is not done yet (a patch's solve depends only on its task).
// - A usable worker is free when it holds no patch of this job and does not report itself busy
//   on one (a worker that came back may still be solving the patch it had).
// - An assignment must be acknowledged within ack_timeout_s: the worker reports itself busy on
//   the patch, or its result arrives. Otherwise the patch goes back to the queue and the worker is
//   passed over for the rest of the job (a participant that announces itself idle and never
//   answers cannot hold a patch). A passed-over worker that later shows itself busy on one of the
//   job's patches is usable again: it was slow, not deaf.
// - patch_timeout_s (0: never) bounds an acknowledged patch's solve.
// - No usable worker for worker_wait_s (at the start: fewer than min_workers) fails the job.
// - A patch whose result failed max_attempts times fails the job.
// - cancel() ends the job; results after it change nothing.

#include <optional>
#include <set>
#include <string>
#include <vector>

#include "sprayplan/dist/transport.h"
#include "sprayplan/stopwatch.h"

namespace sprayplan::dist {

struct SchedulerPolicy {
  int min_workers = 1;         // wait for this many usable workers before the first assignment
  double worker_wait_s = 60;   // no usable worker this long (at the start: too few): the job fails
  double patch_timeout_s = 0;  // an acknowledged patch solved longer than this goes back; 0: never
  double ack_timeout_s = 10;   // an assignment not acknowledged this long goes back
  int max_attempts = 3;        // failed results of one patch before the job fails
  bool validate(std::string* error) const;
};

class PatchScheduler {
 public:
  enum class Phase { kPending, kAssigned, kDone };
  struct Patch {
    Phase phase = Phase::kPending;
    std::string worker;  // the current (or, when done, the delivering) worker
    int attempt = -1;    // of the latest assignment
    int failures = 0;
    bool acknowledged = false;
    bool reused = false;  // done before the job started (a journal's result)
    Clock::time_point assigned_at{};
    std::string last_error;
  };
  enum class Verdict {
    kAccepted,   // the patch is done with this result
    kDuplicate,  // the patch was done already: the first result stands
    kRetry,      // a failed result: the patch goes back to the queue
    kIgnored,    // not this job's, or the job is over
  };

  PatchScheduler(std::string job_id, int patches, SchedulerPolicy policy, Clock::time_point now);

  /// A patch finished before the job started (resumed from a journal): never assigned.
  void mark_reused(int patch);

  /// Looks at the workers as they are `now`: returns patches to the queue (lost workers, missed
  /// acknowledgements, timeouts) and returns the new assignments to publish, in patch order.
  /// After it, failed() may be true (no usable worker for too long).
  std::vector<Assignment> step(const std::vector<WorkerInfo>& workers, Clock::time_point now);

  /// A result that arrived. `valid`: it matches its task (the caller checked); an invalid or
  /// failed result counts as a failed attempt. After it, failed() may be true.
  Verdict on_result(const PatchResult& result, bool valid, Clock::time_point now);

  void cancel() { cancelled_ = true; }

  bool finished() const { return done_ == static_cast<int>(patches_.size()); }
  bool failed() const { return !failure_.empty(); }
  bool cancelled() const { return cancelled_; }
  /// One line: why the job failed.
  const std::string& failure() const { return failure_; }
  int done() const { return done_; }
  int reused() const { return reused_; }
  int reassignments() const { return reassignments_; }
  int duplicates() const { return duplicates_; }
  const std::vector<Patch>& patches() const { return patches_; }
  const std::set<std::string>& passed_over() const { return passed_over_; }
  /// When the first assignment went out (the time spent waiting for workers); nullopt before.
  std::optional<Clock::time_point> first_assignment() const { return first_assignment_; }

 private:
  void requeue(Patch& p);
  bool over() const { return failed() || cancelled_ || finished(); }

  std::string job_id_;
  SchedulerPolicy policy_;
  std::vector<Patch> patches_;
  std::set<std::string> passed_over_;
  Clock::time_point no_worker_since_;
  bool had_workers_ = false;
  bool cancelled_ = false;
  int done_ = 0, reused_ = 0, reassignments_ = 0, duplicates_ = 0;
  std::string failure_;
  std::optional<Clock::time_point> first_assignment_;
};

}  // namespace sprayplan::dist
