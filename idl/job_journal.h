#pragma once
// The job service's journal in its --state-dir: every accepted request and every finished patch
// result, each file written whole or not at all (AtomicFile: write, fsync, rename), so a service
// killed at any instant restarts with its queue and the patches it had.
//
//   DIR/jobs/<job id>/request.json    {"job_id", "seq", "client", "options_json"}
//   DIR/jobs/<job id>/workpiece.bin   the mesh, bit for bit (a job resumed must hash the same)
//   DIR/jobs/<job id>/state.json      {"state": "QUEUED" | ..., "message"}
//   DIR/jobs/<job id>/patches/<p>.cdr a finished patch's PatchResult, in its DDS (CDR) form
//   DIR/jobs/<job id>/guns.csv, report.json, ...   the outputs, as `plan` writes them
//
// Patch results are kept in the form they travelled in, so the journal needs no second
// serialisation to keep in step with idl/sprayplan.idl.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "dds_service.h"
#include "sprayplan/dist/protocol.h"

namespace sprayplan::dist {

/// A job id the service accepts: 1-200 of [A-Za-z0-9._-], not starting with '.' (it names a
/// folder). False with one line in `why` otherwise.
bool valid_service_job_id(const std::string& id, std::string* why);

struct JournalEntry {
  JobRequest request;
  std::int64_t seq = 0;  // acceptance order
  ServiceState state = ServiceState::kQueued;
  std::string message;
};

class JobJournal {
 public:
  /// Creates DIR/jobs if missing; Error(kEnvironment) when it cannot.
  explicit JobJournal(std::string dir);
  std::string job_dir(const std::string& job_id) const;
  bool exists(const std::string& job_id) const;
  /// Writes the request and the state QUEUED.
  void accept(const JobRequest& request, std::int64_t seq);
  void set_state(const std::string& job_id, ServiceState state, const std::string& message);
  void add_patch(const std::string& job_id, const PatchResult& result);
  /// The finished patches of a job, by patch id (unreadable files are skipped with a warning).
  std::map<int, PatchResult> patches(const std::string& job_id) const;
  /// Every job, in acceptance order.
  std::vector<JournalEntry> load() const;

 private:
  std::string dir_;
};

/// A PatchResult to its CDR bytes and back (the journal's patch files).
std::string serialize(const PatchResult& r);
bool deserialize(const std::string& bytes, PatchResult* r, std::string* why);

}  // namespace sprayplan::dist
