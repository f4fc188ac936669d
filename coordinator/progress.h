#pragma once
// What a run tells while it runs: a one-line progress display for terminals (phase, level,
// iteration, objective, maximum error, elapsed time, an estimate of the time left), redrawn at
// most ten times a second and ending with the final figures; log lines for a journal at
// --log-level info (workers seen, patches assigned, reassigned, done; phases) and debug (every
// iteration); and with --json-progress one JSON object a line on stdout per event, for plant
// software that drives the command line.

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <string>

#include "sprayplan/hierarchy.h"

namespace sprayplan::cli {

enum class LogLevel { kError, kWarn, kInfo, kDebug };

struct LogArguments {
  std::string level = "warn";  // error, warn, info, debug
  bool json_progress = false;
};

/// --log-level and --json-progress on a (sub)command.
void add_log_options(CLI::App& app, LogArguments& args);
/// Error(kUsage) for an unknown level name.
LogLevel parse_log_level(const std::string& name);

struct ProgressOptions {
  bool terminal = false;  // draw the progress line (stderr is a terminal and not --quiet)
  LogLevel level = LogLevel::kWarn;
  bool json = false;        // --json-progress: JSON lines on `out`
  std::FILE* err = stderr;  // progress line and log lines
  std::FILE* out = stdout;  // JSON lines
};

class Progress {
 public:
  explicit Progress(bool terminal);
  explicit Progress(const ProgressOptions& options);
  ~Progress();
  void operator()(const ProgressEvent& e);
  /// Clears the progress line.
  void done();
  /// Ends the run: the line shows `figures` (terminal), an info line says them, and a JSON
  /// {"event":"done",...} line carries `json_fields` (a JSON object's members, without braces).
  void finish(const std::string& figures, const std::string& json_fields);
  /// A warning: a log line at warn level and above, and a JSON "warning" event.
  void warn(const std::string& text);
  bool enabled() const { return options_.terminal; }

  /// The progress line for an event at `elapsed_s` (no escape codes), for tests.
  std::string line(const ProgressEvent& e, double elapsed_s);

 private:
  void log(const char* level, const std::string& text);
  void json(const ProgressEvent& e, double elapsed_s);
  double eta_s(const ProgressEvent& e, double elapsed_s);

  ProgressOptions options_;
  bool dirty_ = false;
  std::chrono::steady_clock::time_point last_{};
  std::chrono::steady_clock::time_point start_;
  // For the estimate of the time left.
  std::string phase_;
  double phase_start_s_ = 0;
  double solve_start_s_ = -1;
  int level_ = -1;
  double level_work_done_ = 0, level_time_done_ = 0;
};

bool stderr_is_terminal();

}  // namespace sprayplan::cli
