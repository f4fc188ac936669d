#pragma once
// The messages between a coordinator and its workers (ARCHITECTURE: transport rules), as plain
// C++ values. Both transports carry exactly these: the in-process one by value, Fast DDS through
// the IDL types of idl/sprayplan.idl and the conversion in idl/. Every received message is
// checked with validate() before use; an invalid one is dropped with a log line, never trusted.
//
// Units: mm, s, mm³/s. Indices into the job's global sample and gun numbering.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/mesh.h"
#include "sprayplan/planner.h"

namespace sprayplan::dist {

// 2: per-gun distance intervals; 3: neighbour angle; 4: Gauss–Newton's settings and the rounds'
// solver; 5: the settings are the plan options' JSON form
inline constexpr std::uint32_t kProtocolVersion = 5;

/// How a worker solves a patch: the plan options in force, in their one JSON form
/// (options_json.h, report.json's "parameters"), so that the worker solves with
/// PlanOptions::hierarchy() of them as a local plan does; and the deposition tables themselves
/// (a worker on another PC cannot read the coordinator's CSV files), for the opening angle and
/// flow rate of those options.
struct SolveSettings {
  std::string options_json;
  std::vector<double> profile_h_per_sr;  // H at evenly spaced θ over [0, γ]
  std::vector<double> efficiency_zeta;   // ζ at 0°, 1°, …, 90°
};

/// The plan options a job's settings carry, validated, without the coordinator's file paths
/// (the tables travel instead): Error(kInput) naming what is wrong.
PlanOptions solve_options(const SolveSettings& settings);

/// Published once per job, durable: a worker that starts late still gets it.
struct JobDescription {
  std::uint32_t protocol_version = kProtocolVersion;
  std::string job_id;
  Mesh workpiece;  // as the coordinator uses it: loaded, scaled, flipped (targets not needed)
  SolveSettings settings;
  std::int32_t patches = 0;
};

/// One patch's problem: its own samples and guns first, then the halo (SPEC §2 visibility on the
/// whole workpiece: the guns that see its samples and the samples its guns see).
struct PatchTask {
  std::uint32_t protocol_version = kProtocolVersion;
  std::string job_id;
  std::int32_t patch_id = 0;
  // Samples in the patch's objective: [0, owned_samples) are the patch's own.
  std::vector<Index> sample_ids;
  Points sample_position, sample_normal;
  Eigen::VectorXd target_mm;
  Eigen::VectorXd background_mm;  // deposit of the guns outside the patch, fixed
  std::vector<std::uint8_t> interior;
  Index owned_samples = 0;
  struct Level {
    double spacing_mm = 0;
    std::vector<Index> gun_ids;
    Points base, direction;
    std::vector<std::uint8_t> on_strip;
    Eigen::VectorXd distance_lo_mm, distance_hi_mm;  // each gun's admissible interval (SPEC §2)
    Index owned_guns = 0;                            // [0, owned_guns) are the patch's own
  };
  std::vector<Level> levels;  // coarsest first
  /// When the coordinator solved a coarser level globally: levels[0]'s transferred start
  /// (distances, unscaled times, and c = N_coarse/N); empty otherwise (start from t*).
  Eigen::VectorXd start_distance_mm, start_time_s;
  double start_scale = 1;
};

/// The coordinator's choice of worker for a patch; a newer attempt supersedes an older one.
struct Assignment {
  std::string job_id;
  std::int32_t patch_id = 0;
  std::string worker_id;
  std::int32_t attempt = 0;
};

/// A worker's answer. Only the patch's own guns and samples are stitched.
struct PatchResult {
  std::uint32_t protocol_version = kProtocolVersion;
  std::string job_id;
  std::int32_t patch_id = 0;
  std::string worker_id;
  std::int32_t attempt = 0;
  bool ok = true;
  std::string error;           // when !ok: one line
  std::vector<Index> gun_ids;  // finest level, owned
  Eigen::VectorXd distance_mm, time_s;
  std::vector<Index> sample_ids;  // owned
  Eigen::VectorXd weight;         // the kept weighted-least-squares round's weights
  // What happened, for report.json.
  std::int64_t pairs = 0;
  std::vector<std::int32_t> iterations;  // per level, correction included
  double objective = 0;                  // the finest level's final Z
  std::int32_t kept_wls_round = 0;
  double visibility_s = 0, solve_s = 0, total_s = 0;
};

enum class WorkerState : std::int32_t { kIdle = 0, kBusy = 1, kStopping = 2 };

/// Announced by every worker while it lives (DDS: with a liveliness lease ≤ 2 s).
struct WorkerStatus {
  std::string worker_id;
  std::string host;
  std::int32_t threads = 1;
  WorkerState state = WorkerState::kIdle;
  std::string job_id;  // busy: the patch it solves
  std::int32_t patch_id = -1;
  std::string visibility;  // the backend description it would use
};

enum class JobState : std::int32_t { kQueued = 0, kRunning = 1, kSucceeded = 2, kFailed = 3 };

struct JobStatus {
  std::string job_id;
  JobState state = JobState::kQueued;
  std::string phase;
  std::int32_t patches_total = 0, patches_done = 0;
  double objective = 0;
  std::string message;
  /// Set once the coordinator ended the job and withdrew its data: a worker drops the job, also
  /// one that starts later (the status is durable, a disposal may not reach late joiners).
  bool data_released = false;
};

/// Payload bytes a message carries (its arrays and strings; CDR adds alignment and headers,
/// a few per cent): the figure the benchmarks report as traffic.
std::size_t payload_bytes(const JobDescription& m);
std::size_t payload_bytes(const PatchTask& m);
std::size_t payload_bytes(const PatchResult& m);

/// Checks a received message (sizes, index ranges, finite numbers, version, job id non-empty).
/// `gun_count`/`sample_count` bound the indices where known (0: unknown).
bool validate(const JobDescription& m, std::string* why);
bool validate(const PatchTask& m, std::string* why, Index sample_count = 0);
bool validate(const PatchResult& m, std::string* why, Index gun_count = 0, Index sample_count = 0);
bool validate(const Assignment& m, std::string* why);
bool validate(const WorkerStatus& m, std::string* why);

}  // namespace sprayplan::dist
