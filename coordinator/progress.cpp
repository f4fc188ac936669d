#include "progress.h"

#include <unistd.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "sprayplan/error.h"

namespace sprayplan::cli {

bool stderr_is_terminal() { return isatty(STDERR_FILENO) == 1; }

void add_log_options(CLI::App& app, LogArguments& a) {
  app.add_option("--log-level", a.level,
                 "error, warn (default: warnings), info (phases, workers seen, patches assigned, reassigned and "
                 "done, one line each, for a journal) or debug (also every iteration)")
      ->capture_default_str();
  app.add_flag("--json-progress", a.json_progress,
               "one JSON object a line on stdout per event (phase, iteration, info, warning, done)");
}

LogLevel parse_log_level(const std::string& name) {
  if (name == "error") return LogLevel::kError;
  if (name == "warn") return LogLevel::kWarn;
  if (name == "info") return LogLevel::kInfo;
  if (name == "debug") return LogLevel::kDebug;
  throw usage_error("--log-level must be error, warn, info or debug, got '" + name + "'");
}

namespace {

std::string duration(double s) {
  char b[32];
  if (s < 100)
    std::snprintf(b, sizeof b, "%.0f s", std::max(0.0, s));
  else if (s < 6000)
    std::snprintf(b, sizeof b, "%.0f min", s / 60);
  else
    std::snprintf(b, sizeof b, "%.1f h", s / 3600);
  return b;
}

/// What the phase is doing, for the line ("level" alone read "level level 1/3").
std::string phase_words(const ProgressEvent& e) {
  if (e.phase == "level") return "solving";
  if (e.phase == "correction") return "correcting times";
  if (e.phase == "wls") return "weighted round " + std::to_string(e.round);
  if (e.phase == "global wls") return "global weighted round " + std::to_string(e.round);
  return e.phase;
}

bool solver_phase(const std::string& p) { return p == "level" || p == "correction" || p == "wls"; }

}  // namespace

Progress::Progress(bool terminal) : Progress(ProgressOptions{terminal}) {}

Progress::Progress(const ProgressOptions& options) : options_(options), start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() { done(); }

double Progress::eta_s(const ProgressEvent& e, double t) {
  if (e.phase == "patches" && e.levels > 0 && e.iteration > 0)
    return (t - phase_start_s_) * (e.levels - e.iteration) / e.iteration;
  // The levels of the hierarchy: each has about twice the guns of the one before, so twice the
  // work; the time the finished levels took per unit of work prices the rest (the weighted
  // rounds of the finest level are not counted: how many run depends on the errors).
  if (solver_phase(e.phase) && e.levels > 0 && level_work_done_ > 0 && e.level < e.levels) {
    double rest = 0.5 * std::ldexp(1.0, e.level);
    for (int k = e.level + 1; k < e.levels; ++k) rest += std::ldexp(1.0, k);
    return level_time_done_ / level_work_done_ * rest;
  }
  return -1;
}

std::string Progress::line(const ProgressEvent& e, double t) {
  char head[32];
  std::snprintf(head, sizeof head, "[%6.1f s] ", t);
  std::string s = head + phase_words(e);
  if (e.iteration == 0 && e.detail.empty()) return s;
  char b[160];
  if (e.phase == "patches") {
    std::snprintf(b, sizeof b, " %d/%d", e.iteration, e.levels);
    s += b;
  } else {
    if (e.levels > 0) {
      std::snprintf(b, sizeof b, " · level %d/%d", e.level + 1, e.levels);
      s += b;
    }
    std::snprintf(b, sizeof b, " · it %d · Z %.4e · max error %.3f %%", e.iteration, e.objective,
                  100 * e.max_abs_rel_error);
    s += b;
  }
  const double eta = eta_s(e, t);
  if (eta >= 0) s += " · ≈ " + duration(eta) + " left";
  return s;
}

void Progress::log(const char* level, const std::string& text) {
  if (options_.terminal && dirty_) std::fprintf(options_.err, "\r\033[K");
  dirty_ = false;
  std::fprintf(options_.err, "sprayplan: %s: %s\n", level, text.c_str());
  std::fflush(options_.err);
}

void Progress::json(const ProgressEvent& e, double t) {
  nlohmann::ordered_json j;
  j["event"] = !e.detail.empty() ? "info" : e.iteration == 0 ? "phase" : "iteration";
  j["phase"] = e.phase;
  j["elapsed_s"] = t;
  if (e.iteration > 0 || e.levels > 0) {
    j["level"] = e.level;
    j["levels"] = e.levels;
    j["round"] = e.round;
    j["iteration"] = e.iteration;
    j["objective"] = e.objective;
    j["max_abs_rel_error"] = e.max_abs_rel_error;
  }
  if (!e.detail.empty()) j["message"] = e.detail;
  const double eta = eta_s(e, t);
  if (eta >= 0) j["eta_s"] = eta;
  const std::string text = j.dump();
  std::fprintf(options_.out, "%s\n", text.c_str());
  std::fflush(options_.out);
}

void Progress::operator()(const ProgressEvent& e) {
  const auto now = std::chrono::steady_clock::now();
  const double t = std::chrono::duration<double>(now - start_).count();
  // Bookkeeping for the estimate: phase starts and finished levels.
  if (e.phase != phase_) {
    phase_ = e.phase;
    phase_start_s_ = t;
  }
  if (solver_phase(e.phase)) {
    if (solve_start_s_ < 0) solve_start_s_ = t;
    if (e.level != level_) {
      if (level_ >= 0 && e.level > level_) {
        level_work_done_ += std::ldexp(1.0, level_);
        level_time_done_ = t - solve_start_s_;
      }
      level_ = e.level;
    }
  }
  if (options_.json) json(e, t);
  if (!e.detail.empty()) {
    if (options_.level >= LogLevel::kInfo) log("info", e.detail);
  } else if (e.iteration == 0) {
    if (options_.level >= LogLevel::kInfo) {
      char b[48];
      std::snprintf(b, sizeof b, " (at %.1f s)", t);
      log("info", e.phase + b);
    }
  } else if (options_.level >= LogLevel::kDebug) {
    log("debug", line(e, t).substr(11));
  }
  if (!options_.terminal) return;
  const bool phase_only = e.iteration == 0 && e.detail.empty();
  if (!phase_only && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  std::fprintf(options_.err, "\r\033[K%s", line(e, t).c_str());
  std::fflush(options_.err);
  dirty_ = true;
}

void Progress::warn(const std::string& text) {
  if (options_.json) {
    nlohmann::ordered_json j;
    j["event"] = "warning";
    j["message"] = text;
    std::fprintf(options_.out, "%s\n", j.dump().c_str());
    std::fflush(options_.out);
  }
  if (options_.level >= LogLevel::kWarn) log("warning", text);
}

void Progress::finish(const std::string& figures, const std::string& json_fields) {
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (options_.json) {
    char b[64];
    std::snprintf(b, sizeof b, "{\"event\":\"done\",\"elapsed_s\":%.6g", t);
    std::fprintf(options_.out, "%s%s%s}\n", b, json_fields.empty() ? "" : ",", json_fields.c_str());
    std::fflush(options_.out);
  }
  if (options_.terminal) {
    char head[32];
    std::snprintf(head, sizeof head, "[%6.1f s] ", t);
    std::fprintf(options_.err, "\r\033[K%sdone: %s\n", head, figures.c_str());
    std::fflush(options_.err);
    dirty_ = false;
  } else if (options_.level >= LogLevel::kInfo) {
    log("info", "done: " + figures);
  }
}

void Progress::done() {
  if (options_.terminal && dirty_) {
    std::fprintf(options_.err, "\r\033[K");
    std::fflush(options_.err);
    dirty_ = false;
  }
}

}  // namespace sprayplan::cli
