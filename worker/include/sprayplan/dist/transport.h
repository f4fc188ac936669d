#pragma once
// The narrow interface between a coordinator and its workers (ARCHITECTURE: transport rules):
// publish the job, tasks and assignments, receive results, learn of workers coming and going.
// Two implementations: in-process (in_process_transport.h; `sprayplan plan --workers N`) and
// Fast DDS (idl/dds_transport.h; `sprayplan coordinator` / `sprayplan worker`). The same
// Coordinator and Worker code runs over both.
//
// Every method may be called from the thread that owns the endpoint; implementations are
// thread-safe against their own delivery threads. Received messages are validated before they
// are handed out; the invalid ones are dropped and counted.

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sprayplan/dist/protocol.h"

namespace sprayplan::dist {

/// A worker as the coordinator sees it.
struct WorkerInfo {
  WorkerStatus status;
  bool alive = true;  // false once its liveliness was lost (or it left)
};

class CoordinatorTransport {
 public:
  virtual ~CoordinatorTransport() = default;
  virtual void publish_job(const JobDescription& job) = 0;   // durable, once per job
  virtual void publish_task(const PatchTask& task) = 0;      // durable, keyed by (job, patch)
  virtual void publish_assignment(const Assignment& a) = 0;  // keyed by (job, patch)
  virtual void publish_status(const JobStatus& s) = 0;
  /// The workers known now, the dead ones included (alive = false) until they come back.
  virtual std::vector<WorkerInfo> workers() = 0;
  /// The next result, or nullopt after `timeout` (or when the worker set changed: the caller
  /// then looks at workers() again).
  virtual std::optional<PatchResult> wait_result(std::chrono::milliseconds timeout) = 0;
  /// The job is over: workers may drop its data.
  virtual void end_job(const std::string& job_id) = 0;
  /// Messages dropped by validation so far.
  virtual std::int64_t rejected() const = 0;
};

class WorkerTransport {
 public:
  virtual ~WorkerTransport() = default;
  virtual void publish_status(const WorkerStatus& s) = 0;
  /// The next assignment to this worker, or nullopt after `timeout`.
  virtual std::optional<Assignment> wait_assignment(std::chrono::milliseconds timeout) = 0;
  /// The job and task, once they have arrived (durable: also when published before this worker
  /// started); nullptr until then.
  virtual std::shared_ptr<const JobDescription> job(const std::string& job_id) = 0;
  virtual std::shared_ptr<const PatchTask> task(const std::string& job_id, std::int32_t patch_id) = 0;
  /// The tasks this endpoint holds a copy of: over DDS only those asked for and not yet solved
  /// (a worker's memory follows its own patches); the in-process hub shares one copy of each
  /// between all its workers and the coordinator, so its endpoints hold none.
  virtual std::size_t held_tasks() const = 0;
  virtual void publish_result(const PatchResult& r) = 0;
  /// True once the coordinator ended this job (a late assignment for it is stale).
  virtual bool job_ended(const std::string& job_id) = 0;
  virtual std::int64_t rejected() const = 0;
};

}  // namespace sprayplan::dist
