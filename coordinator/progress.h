#pragma once
// A one-line progress display for terminals (phase, level, iteration, objective, max error),
// redrawn at most ten times a second; silent when stderr is not a terminal or with --quiet.

#include <chrono>
#include <string>

#include "sprayplan/hierarchy.h"

namespace sprayplan::cli {

class Progress {
 public:
  explicit Progress(bool enabled);
  ~Progress();
  void operator()(const ProgressEvent& e);
  void done();
  bool enabled() const { return enabled_; }

 private:
  bool enabled_;
  bool dirty_ = false;
  std::chrono::steady_clock::time_point last_{};
  std::chrono::steady_clock::time_point start_;
};

bool stderr_is_terminal();

}  // namespace sprayplan::cli
