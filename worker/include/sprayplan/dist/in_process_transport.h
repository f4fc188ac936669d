#pragma once
// The in-process transport: coordinator and workers in one process (`sprayplan plan --workers
// N`), no network and no DDS set-up. A hub holds what DDS would hold: the job and the tasks
// (durable: a worker that attaches late sees them), assignments, results, worker states.
// Messages pass by value and are validated on receipt like DDS samples.

#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <set>

#include "sprayplan/dist/transport.h"

namespace sprayplan::dist {

class InProcessHub : public std::enable_shared_from_this<InProcessHub> {
 public:
  static std::shared_ptr<InProcessHub> create() { return std::shared_ptr<InProcessHub>(new InProcessHub()); }
  std::unique_ptr<CoordinatorTransport> coordinator();
  /// A worker endpoint; destroying it is the worker leaving (its liveliness is lost).
  std::unique_ptr<WorkerTransport> worker(const std::string& worker_id);
  /// Tests: the worker is gone as if killed (nothing it sends arrives any more).
  void kill(const std::string& worker_id);

 private:
  InProcessHub() = default;
  friend class InProcessCoordinator;
  friend class InProcessWorker;

  std::mutex mutex_;
  std::condition_variable changed_;
  std::uint64_t worker_generation_ = 0;
  std::map<std::string, std::shared_ptr<const JobDescription>> jobs_;
  std::map<std::pair<std::string, std::int32_t>, std::shared_ptr<const PatchTask>> tasks_;
  std::map<std::string, std::deque<Assignment>> assignments_;  // by worker
  std::deque<PatchResult> results_;
  std::map<std::string, WorkerInfo> workers_;
  std::set<std::string> killed_, ended_;
  JobStatus last_status_;
};

}  // namespace sprayplan::dist
