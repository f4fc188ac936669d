#pragma once
// The plant-facing topics of the job service (`sprayplan serve`) over Fast DDS, for both sides:
// the service takes requests and cancels and publishes progress and results; a client
// (`sprayplan submit`, `jobs`, `cancel`, or a plant's own program on any DDS vendor) does the
// opposite. Types: idl/sprayplan.idl (JobRequest, JobCancel, JobProgress, JobResult).
//
// Topics and QoS (all RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1 per instance, keyed by job_id; the
// table and the reasons are in deploy/README.md; a profile file may override them by name):
//   sprayplan/job_request   client -> service  durable: a service started after the request gets it
//   sprayplan/job_cancel    client -> service  durable, likewise
//   sprayplan/job_progress  service -> client  durable: a late reader sees the latest state of every job
//   sprayplan/job_result    service -> client  durable for the last K jobs (older ones are unregistered)
//
// One participant per endpoint, from the process's one profile source (dds_transport.h: the
// built-in localhost-only profile unless a file is given). No listeners: the calls take what has
// arrived; nothing runs behind the caller's back.

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dds_transport.h"
#include "sprayplan/mesh.h"

namespace sprayplan::dist {

enum class ServiceState : std::int32_t { kQueued = 0, kRunning = 1, kSucceeded = 2, kFailed = 3, kCancelled = 4 };
/// "QUEUED", "RUNNING", "SUCCEEDED", "FAILED", "CANCELLED".
const char* service_state_name(ServiceState s);
inline bool is_final(ServiceState s) {
  return s == ServiceState::kSucceeded || s == ServiceState::kFailed || s == ServiceState::kCancelled;
}

struct JobRequest {
  std::string job_id;
  Mesh workpiece;            // mm; vertex_target_mm optional
  std::string options_json;  // the --config schema: {"long-option-name": value, ...}
  std::string client;
};

struct JobProgress {
  std::string job_id;
  ServiceState state = ServiceState::kQueued;
  std::string phase;
  int patches_done = 0, patches_total = 0;
  double objective = 0;
  double eta_s = -1;
  int queue_position = -1;
  std::string message;
};

struct JobResult {
  std::string job_id;
  ServiceState state = ServiceState::kSucceeded;
  std::string message, guns_csv, report_json;
  long guns = 0, samples = 0;
  double interior_mean_abs_rel_error = 0, interior_max_abs_rel_error = 0;
  double seconds = 0;
};

/// A request that arrived malformed (arrays of the wrong length, face indices out of range):
/// the service answers it FAILED with `why`. Requests whose id cannot be answered are dropped.
struct BadRequest {
  std::string job_id, why;
};

class ServiceEndpoint {
 public:
  enum class Role { kService, kClient };
  /// Throws environment_error (one line) when DDS cannot start. `keep_results`: how many jobs'
  /// results the service's writer keeps for late readers.
  ServiceEndpoint(const DdsOptions& options, Role role, int keep_results = 32);
  ~ServiceEndpoint();
  ServiceEndpoint(const ServiceEndpoint&) = delete;
  ServiceEndpoint& operator=(const ServiceEndpoint&) = delete;

  // Service side.
  std::vector<JobRequest> take_requests(std::vector<BadRequest>* bad);
  std::vector<std::string> take_cancels();
  void publish_progress(const JobProgress& p);
  void publish_result(const JobResult& r);

  // Client side.
  void publish_request(const JobRequest& r);
  void publish_cancel(const std::string& job_id);
  /// The latest progress of every job seen so far (taken from the reader and kept here).
  const std::map<std::string, JobProgress>& progress();
  std::optional<JobResult> result(const std::string& job_id);
  /// True once a service's progress writer is matched (a service is there to hear requests).
  bool service_present();

  /// Samples dropped by validation so far.
  std::int64_t rejected() const;
  /// The endpoints whose QoS came from the profile file ("sprayplan/job_result writer", ...): a
  /// <data_writer> or <data_reader> profile named like the topic overrides the code's QoS (the
  /// memory policy, resource limits and data sharing stay the code's: wrong values there fail
  /// silently in Fast DDS 2.9).
  const std::vector<std::string>& overridden_qos() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sprayplan::dist
