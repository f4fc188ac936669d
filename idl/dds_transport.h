#pragma once
// The Fast DDS (2.9) implementation of the coordinator/worker transport (worker/include/sprayplan/
// dist/transport.h). One DomainParticipant per transport object, created and checked in the
// factory (Fast DDS example shape: entities built in the constructor, released in the
// destructor); nothing throws out of a DDS listener.
//
// Topics (all RELIABLE; types in idl/sprayplan.idl; QoS in dds_transport.cpp and deploy/README.md):
//   sprayplan/job            JobDescription  key job_id          TRANSIENT_LOCAL, KEEP_LAST 1
//   sprayplan/task           PatchTask       key job_id+patch_id TRANSIENT_LOCAL, KEEP_LAST 1
//   sprayplan/assignment     Assignment      key job_id+patch_id TRANSIENT_LOCAL, KEEP_LAST 1
//   sprayplan/result         PatchResult     key job_id+patch_id TRANSIENT_LOCAL, KEEP_LAST 1 (reader 8)
//   sprayplan/worker_status  WorkerStatus    key worker_id       TRANSIENT_LOCAL, KEEP_LAST 1, liveliness lease
//   sprayplan/job_status     JobStatus       key job_id          TRANSIENT_LOCAL, KEEP_LAST 1
//
// Behaviour the Coordinator and Worker can rely on (beyond transport.h):
// - publish_* block until the sample is serialised and handed to the transports (synchronous
//   writers; about 3.5 ms per MB: a 20 MB task takes ~0.07–0.15 s). They throw
//   std::invalid_argument for a message that fails validate() (or an id over 255 bytes) and
//   sprayplan::environment_error when DDS refuses the write. Nothing is published behind the
//   caller's back: worker status goes out only when the Worker calls publish_status.
// - workers(): every worker whose status ever arrived, sorted by id. alive = false when its
//   status instance is disposed (its transport was destroyed: noticed within milliseconds) or its
//   writer lost liveliness or was unmatched (process killed, network gone: after about lease_s);
//   alive again when a status sample from a new writer arrives (a restarted worker).
// - wait_result() returns nullopt at once when the worker set changed (a worker appeared, its
//   alive flag or its state changed) since the last workers() or wait_result() call; so the very
//   first call after workers were discovered returns at once unless workers() was called.
//   Results are handed out only for jobs this transport published and has not ended; others
//   (another coordinator's, an ended job's) are ignored without counting as rejected.
// - Late joiners: a worker created after the job/tasks/assignments were published gets them all
//   (the last sample per instance); one created after end_job sees job_ended() == true and none
//   of the job's data. A coordinator created after the workers sees their last status at once.
// - Worker side: wait_assignment() returns only assignments to this worker; a newer attempt for
//   the same patch (to anyone) removes a still-queued older one, but one already handed out is
//   not recalled. The job and task arrive on other topics than the assignment: job()/task() can
//   be nullptr just after an assignment arrives; poll until they are there or job_ended(). A
//   worker keeps every task of the jobs it has seen (all patches, not only its own) until the
//   job ends: memory ≈ the job's total task size.
// - Samples that fail CDR deserialisation are dropped by Fast DDS itself and not counted.
//
// Profiles: without a profile file the participant uses deploy/profiles/localhost.xml, compiled
// into the binary at build time and loaded with load_XML_profiles_string() (UDPv4 on 127.0.0.1,
// unicast discovery, no multicast, no shared memory). A file must define the participant
// profile "sprayplan_participant" (deploy/profiles/*.xml do). One profile source per process:
// Fast DDS keeps loaded profiles in a process-wide registry.

#include <memory>
#include <string>

#include "sprayplan/dist/transport.h"

namespace sprayplan::dist {

struct DdsOptions {
  int domain_id = 0;         // 0–232; each test and each independent cell uses its own
  std::string profile_file;  // empty: the built-in localhost profile
  /// DDS-Security: one participant's folder from deploy/security/make-pki.sh (its identity, the
  /// two CA certificates, the signed governance and its signed permissions; dds_security.h).
  /// Empty: plain DDS. Checked when the participant is made: a bad file is an environment_error.
  std::string security_dir;
  std::string participant_name;  // shown by DDS tools; default "sprayplan coordinator"/"sprayplan worker <id>"
  /// Status writer liveliness, s; announcements every lease/4. A worker that dies without leaving
  /// is marked alive = false after about this long.
  double lease_s = 2.0;
  /// How long a silent participant keeps its matches (s): longer than a pause a peer should
  /// survive (a SIGSTOP, a short network gap), since Fast DDS 2.9 may not re-match a dropped peer.
  double participant_lease_s = 20.0;
  /// Coordinator side: the longest liveliness lease a worker may offer, and how long a worker's
  /// death goes unnoticed (Fast DDS 2.9 times a writer's liveliness by the reader's requested
  /// lease). A worker with a longer one (a --lease 3600) does not match and is never used, so the
  /// coordinator's policy, not the worker's, bounds it (offered lease <= requested lease).
  double max_worker_lease_s = 2;
  bool validate(std::string* error) const;
};

/// Throws sprayplan::environment_error (exit 4) with one line when the options are invalid, the
/// profile cannot be loaded, or the participant, a topic or an endpoint cannot be created.
std::unique_ptr<CoordinatorTransport> make_dds_coordinator_transport(const DdsOptions& options);
std::unique_ptr<WorkerTransport> make_dds_worker_transport(const DdsOptions& options, const std::string& worker_id);

/// The built-in localhost profile (deploy/profiles/localhost.xml as it was at build time).
const std::string& dds_localhost_profile_xml();

}  // namespace sprayplan::dist
