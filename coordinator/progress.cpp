#include "progress.h"

#include <unistd.h>

#include <cstdio>

namespace sprayplan::cli {

bool stderr_is_terminal() { return isatty(STDERR_FILENO) == 1; }

Progress::Progress(bool enabled) : enabled_(enabled), start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() { done(); }

void Progress::operator()(const ProgressEvent& e) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  const bool phase_only = e.iteration == 0;
  if (!phase_only && now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  const double t = std::chrono::duration<double>(now - start_).count();
  if (phase_only) {
    std::fprintf(stderr, "\r\033[K[%6.1f s] %s", t, e.phase.c_str());
  } else {
    std::fprintf(stderr, "\r\033[K[%6.1f s] %s level %d/%d%s it %d  Z %.4e  max error %.3f %%", t, e.phase.c_str(),
                 e.level + 1, e.levels, e.round > 0 ? (" round " + std::to_string(e.round)).c_str() : "", e.iteration,
                 e.objective, 100 * e.max_abs_rel_error);
  }
  std::fflush(stderr);
  dirty_ = true;
}

void Progress::done() {
  if (enabled_ && dirty_) {
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
    dirty_ = false;
  }
}

}  // namespace sprayplan::cli
