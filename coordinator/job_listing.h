// The listing of `jobs`, one function for `sprayplan jobs` and the Cyclone client
// (sprayplan-cyclone-client jobs): a plant's scripts read the same columns and JSON keys from
// either vendor's client.
#pragma once

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

namespace sprayplan::cli {

/// One job's progress as both clients hold it.
struct JobRow {
  const std::string& job_id;
  const char* state;  // QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED
  const std::string& phase;
  long long patches_done, patches_total;
  double objective;
  double eta_s;              // < 0: unknown
  long long queue_position;  // < 0: not queued
  const std::string& message;
};

inline void print_job_header(bool json) {
  if (!json) std::printf("%-40s %-10s %-16s %9s %8s  %s\n", "JOB", "STATE", "PHASE", "PATCHES", "ETA_S", "MESSAGE");
}

/// One line: a table row, or one JSON object (`--json`).
inline void print_job(const JobRow& r, bool json) {
  if (json) {
    std::printf("%s\n", nlohmann::json{{"job_id", r.job_id},
                                       {"state", r.state},
                                       {"phase", r.phase},
                                       {"patches_done", r.patches_done},
                                       {"patches_total", r.patches_total},
                                       {"objective", r.objective},
                                       {"eta_s", r.eta_s},
                                       {"queue_position", r.queue_position},
                                       {"message", r.message}}
                            .dump()
                            .c_str());
  } else {
    std::printf("%-40s %-10s %-16s %4lld/%-4lld %8.0f  %s\n", r.job_id.c_str(), r.state, r.phase.c_str(),
                r.patches_done, r.patches_total, r.eta_s, r.message.c_str());
  }
}

}  // namespace sprayplan::cli
