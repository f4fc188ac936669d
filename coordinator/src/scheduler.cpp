#include "sprayplan/dist/scheduler.h"

#include <map>

namespace sprayplan::dist {

namespace {

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

bool SchedulerPolicy::validate(std::string* error) const {
  std::string why;
  if (min_workers < 1)
    why = "min_workers must be >= 1, got " + std::to_string(min_workers);
  else if (!(worker_wait_s > 0))
    why = "worker_wait_s must be > 0";
  else if (!(patch_timeout_s >= 0))
    why = "patch_timeout_s must be >= 0";
  else if (!(ack_timeout_s > 0 && ack_timeout_s <= 3600))
    why = "ack_timeout_s must lie in (0, 3600]";
  else if (max_attempts < 1)
    why = "max_attempts must be >= 1, got " + std::to_string(max_attempts);
  if (why.empty()) return true;
  if (error) *error = why;
  return false;
}

PatchScheduler::PatchScheduler(std::string job_id, int patches, SchedulerPolicy policy, Clock::time_point now)
    : job_id_(std::move(job_id)), policy_(policy), patches_(static_cast<size_t>(patches)), no_worker_since_(now) {}

void PatchScheduler::mark_reused(int patch) {
  Patch& p = patches_.at(static_cast<size_t>(patch));
  if (p.phase == Phase::kDone) return;
  p.phase = Phase::kDone;
  p.reused = true;
  ++done_;
  ++reused_;
}

void PatchScheduler::requeue(Patch& p) {
  p.phase = Phase::kPending;
  p.acknowledged = false;
  ++reassignments_;
}

std::vector<Assignment> PatchScheduler::step(const std::vector<WorkerInfo>& workers, Clock::time_point now) {
  std::vector<Assignment> out;
  if (over()) return out;
  std::map<std::string, const WorkerStatus*> alive;
  for (const WorkerInfo& w : workers)
    if (w.alive && w.status.state != WorkerState::kStopping) alive[w.status.worker_id] = &w.status;
  auto busy_here = [&](const WorkerStatus& s) { return s.state == WorkerState::kBusy && s.job_id == job_id_; };
  for (const auto& [id, s] : alive)
    if (busy_here(*s)) passed_over_.erase(id);

  for (int i = 0; i < static_cast<int>(patches_.size()); ++i) {
    Patch& p = patches_[i];
    if (p.phase != Phase::kAssigned) continue;
    auto w = alive.find(p.worker);
    if (w == alive.end()) {  // lost (or stopping): someone else takes it
      requeue(p);
      continue;
    }
    if (!p.acknowledged) {
      if (busy_here(*w->second) && w->second->patch_id == i) {
        p.acknowledged = true;
        p.assigned_at = now;  // the solve's clock starts when the worker has it
      } else if (seconds_between(p.assigned_at, now) > policy_.ack_timeout_s) {
        passed_over_.insert(p.worker);
        requeue(p);
        continue;
      }
    }
    if (p.acknowledged && policy_.patch_timeout_s > 0 && seconds_between(p.assigned_at, now) > policy_.patch_timeout_s)
      requeue(p);
  }

  std::vector<std::string> usable;
  for (const auto& [id, s] : alive)
    if (!passed_over_.count(id)) usable.push_back(id);
  if (!had_workers_ && static_cast<int>(usable.size()) >= policy_.min_workers) had_workers_ = true;
  if (usable.empty() || !had_workers_) {
    if (seconds_between(no_worker_since_, now) > policy_.worker_wait_s) {
      const std::string wait = std::to_string(static_cast<int>(policy_.worker_wait_s)) + " s";
      if (!had_workers_)
        failure_ = "fewer than " + std::to_string(policy_.min_workers) + " worker(s) came within " + wait;
      else if (!passed_over_.empty() && !alive.empty())
        failure_ = "no usable worker for " + wait + ": " + std::to_string(passed_over_.size()) +
                   " worker(s) passed over for not acknowledging an assignment within " +
                   std::to_string(static_cast<int>(policy_.ack_timeout_s)) + " s";
      else
        failure_ = "every worker was lost and none came back within " + wait;
    }
    return out;
  }
  no_worker_since_ = now;

  // Free: holding no patch of this job and not solving one that is still open (a worker that
  // came back may still be on the patch it had when it was lost).
  std::set<std::string> held;
  for (const Patch& p : patches_)
    if (p.phase == Phase::kAssigned) held.insert(p.worker);
  std::vector<std::string> free;
  for (const std::string& id : usable) {
    const WorkerStatus& s = *alive[id];
    const bool on_open_patch = busy_here(s) && s.patch_id >= 0 && s.patch_id < static_cast<int>(patches_.size()) &&
                               patches_[s.patch_id].phase != Phase::kDone;
    if (!held.count(id) && !on_open_patch) free.push_back(id);
  }
  auto w = free.begin();
  for (int i = 0; i < static_cast<int>(patches_.size()) && w != free.end(); ++i) {
    Patch& p = patches_[i];
    if (p.phase != Phase::kPending) continue;
    p.phase = Phase::kAssigned;
    p.worker = *w++;
    ++p.attempt;
    p.acknowledged = false;
    p.assigned_at = now;
    out.push_back({job_id_, i, p.worker, p.attempt});
    if (!first_assignment_) first_assignment_ = now;
  }
  return out;
}

PatchScheduler::Verdict PatchScheduler::on_result(const PatchResult& r, bool valid, Clock::time_point) {
  if (failed() || cancelled_) return Verdict::kIgnored;
  if (r.job_id != job_id_ || r.patch_id < 0 || r.patch_id >= static_cast<int>(patches_.size()))
    return Verdict::kIgnored;
  Patch& p = patches_[r.patch_id];
  passed_over_.erase(r.worker_id);  // it answers
  if (p.phase == Phase::kDone) {
    ++duplicates_;
    return Verdict::kDuplicate;
  }
  if (!r.ok || !valid) {
    p.last_error = r.ok ? std::string("the result does not match its patch's guns and samples") : r.error;
    if (++p.failures >= policy_.max_attempts)
      failure_ = "patch " + std::to_string(r.patch_id) + " failed on " + std::to_string(policy_.max_attempts) +
                 " attempts; last: " + p.last_error;
    if (p.phase == Phase::kAssigned && p.worker == r.worker_id) {
      p.phase = Phase::kPending;
      p.acknowledged = false;
    }
    return Verdict::kRetry;
  }
  p.phase = Phase::kDone;
  p.worker = r.worker_id;
  ++done_;
  return Verdict::kAccepted;
}

}  // namespace sprayplan::dist
