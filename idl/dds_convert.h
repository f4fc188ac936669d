#pragma once
// The protocol messages (worker/include/sprayplan/dist/protocol.h) to and from the DDS types that
// fastddsgen generates from idl/sprayplan.idl (namespace sprayplan::dds).
//
// to_dds() copies every field and stamps the protocol version. from_dds() is the receive path:
// it checks what only the DDS form can get wrong (protocol version, flattened #n × 3 arrays whose
// length is not a multiple of 3, enum values out of range, ids longer than a key can hold) and
// then runs the protocol's validate(); it returns false with one line in `why` for a sample that
// must be dropped. `out` is written only on success.
//
// RejectLog counts the dropped samples (CoordinatorTransport/WorkerTransport::rejected()) and
// prints at most one line a second to stderr, so a peer that floods invalid samples cannot flood
// the log.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

#include "sprayplan.h"  // generated: sprayplan::dds::*
#include "sprayplan/dist/protocol.h"

namespace sprayplan::dist {

/// Longest job, worker or patch-related id a DDS key can carry: the generated key hashing
/// serialises keys into a buffer sized for strings of 255 bytes.
inline constexpr std::size_t kMaxIdLength = 255;

sprayplan::dds::JobDescription to_dds(const JobDescription& m);
sprayplan::dds::PatchTask to_dds(const PatchTask& m);
sprayplan::dds::Assignment to_dds(const Assignment& m);
sprayplan::dds::PatchResult to_dds(const PatchResult& m);
sprayplan::dds::WorkerStatus to_dds(const WorkerStatus& m);
sprayplan::dds::JobStatus to_dds(const JobStatus& m);

bool from_dds(const sprayplan::dds::JobDescription& in, JobDescription* out, std::string* why);
bool from_dds(const sprayplan::dds::PatchTask& in, PatchTask* out, std::string* why);
bool from_dds(const sprayplan::dds::Assignment& in, Assignment* out, std::string* why);
bool from_dds(const sprayplan::dds::PatchResult& in, PatchResult* out, std::string* why);
bool from_dds(const sprayplan::dds::WorkerStatus& in, WorkerStatus* out, std::string* why);
bool from_dds(const sprayplan::dds::JobStatus& in, JobStatus* out, std::string* why);

/// Checks what protocol.h has no validate() for (JobStatus) and the ids' lengths of an outgoing
/// message; used on the send path too.
bool validate(const JobStatus& m, std::string* why);
bool id_ok(const std::string& id);

/// Counts dropped samples; logs one line per drop, at most one a second ("… and N more").
class RejectLog {
 public:
  explicit RejectLog(std::string who) : who_(std::move(who)) {}
  /// Thread-safe; never throws.
  void reject(const char* topic, const std::string& why) noexcept;
  std::int64_t count() const { return count_.load(); }

 private:
  std::string who_;
  std::atomic<std::int64_t> count_{0};
  std::mutex mutex_;
  std::chrono::steady_clock::time_point last_log_{};
  std::int64_t unlogged_ = 0;
};

}  // namespace sprayplan::dist
