#pragma once
// Phase timings for the summaries and reports (wall clock, monotonic).

#include <chrono>

namespace sprayplan {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace sprayplan
