// The EGL visibility backend (visibility_egl.h): options, one renderer per thread over a shared
// triangle grid, and the public entry points. docs/visibility-egl.md argues the method.
#include "sprayplan/visibility_egl.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "egl_renderer.h"
#include "sprayplan/error.h"
#include "sprayplan/stopwatch.h"
#include "triangle_grid.h"
#include "visibility_egl_context.h"

namespace sprayplan {

bool EglOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (device_index < -1)
    why << "device_index must be -1 (automatic) or a device index >= 0, got " << device_index;
  else if (platform == Platform::kSurfaceless && device_index >= 0)
    why << "device_index selects an EGL device and cannot be used with the surfaceless platform";
  else if (tile_px < 16 || tile_px > 1024)
    why << "tile_px must lie in [16, 1024] pixels, got " << tile_px;
  else if (atlas_px < tile_px || atlas_px > 8192 || atlas_px % tile_px != 0)
    why << "atlas_px must be a multiple of tile_px (" << tile_px << ") in [tile_px, 8192], got " << atlas_px;
  else if (!(max_half_angle_deg > 0 && max_half_angle_deg <= 75))
    why << "max_half_angle_deg must lie in (0, 75] degrees, got " << max_half_angle_deg;
  else if (!(near_mm > 0 && near_mm <= 10))
    why << "near_mm must lie in (0, 10] mm, got " << near_mm;
  else if (!(cull_cell_mm == 0 || (cull_cell_mm >= 0.01 && cull_cell_mm <= 1e5)))
    why << "cull_cell_mm must be 0 (automatic) or lie in [0.01, 1e5] mm, got " << cull_cell_mm;
  else if (threads < 0 || threads > 64)
    why << "threads must be 0 (one per OpenMP thread) or lie in [1, 64], got " << threads;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

namespace {

/// The backend: the mesh and its triangle grid, shared read-only by one renderer (GL context)
/// per thread of a test() call.
class EglBackend final : public OcclusionBackend {
 public:
  EglBackend(const Mesh& mesh, const EglOptions& o) : options_(o), mesh_(mesh), grid_(mesh_, o.cull_cell_mm) {
    const int n = o.threads > 0 ? o.threads : std::max(1, omp_get_max_threads());
    renderers_.reserve(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) renderers_.push_back(std::make_unique<egl::Renderer>(mesh_, grid_, o));
  }

  std::string name() const override { return "egl"; }
  std::string description() const override {
    std::ostringstream s;
    s << renderers_.front()->context().description() << "; " << renderers_.size() << " context"
      << (renderers_.size() == 1 ? "" : "s") << ", " << options_.tile_px << " px views, " << options_.atlas_px
      << " px atlas";
    return s.str();
  }
  EglStats last_stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
  }

  void test(const Points& g, const Points& axes, const Points& sp, const PairSet& cand, double tol,
            std::vector<std::uint8_t>& visible) override {
    std::lock_guard lock(mutex_);  // one call at a time: each renderer's GL state is its own
    const auto t0 = Clock::now();
    visible.assign(cand.samples.size(), 0);
    // Each sample's own face: the nearest within the hit tolerance, the surface SPEC §2 lets
    // it lie on (a floor of 1 nm keeps samples computed in double on their face when the
    // tolerance is 0).
    // Only for the samples this call's candidates name: compute_visibility calls once a chunk of
    // guns, and a chunk's cones cover a part of the samples.
    own_face_.assign(static_cast<size_t>(sp.rows()), -1);
    used_.assign(static_cast<size_t>(sp.rows()), 0);
    for (Index i : cand.samples) used_[static_cast<size_t>(i)] = 1;
    const double own_mm = std::max(tol, 1e-6);
#pragma omp parallel for schedule(static, 256)
    for (Index i = 0; i < sp.rows(); ++i)
      if (used_[static_cast<size_t>(i)]) own_face_[i] = grid_.nearest_face(sp.row(i).transpose(), own_mm);
    std::atomic<Index> next_gun{0};
    const size_t n = std::min<size_t>(renderers_.size(), static_cast<size_t>(std::max<Index>(1, cand.num_guns() / 64)));
    std::vector<std::exception_ptr> errors(n);
    auto work = [&](size_t k) {
      try {
        renderers_[k]->run(g, axes, sp, own_face_, cand, tol, visible, next_gun);
      } catch (...) {
        errors[k] = std::current_exception();
        next_gun = cand.num_guns();  // the others stop at their next batch
      }
    };
    std::vector<std::thread> threads;
    for (size_t k = 1; k < n; ++k) threads.emplace_back(work, k);
    work(0);
    for (auto& t : threads) t.join();
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
    stats_ = {};
    for (size_t k = 0; k < n; ++k) {
      const EglStats& s = renderers_[k]->stats();
      stats_.views += s.views;
      stats_.batches += s.batches;
      stats_.triangles_drawn += s.triangles_drawn;
      stats_.pairs_rendered += s.pairs_rendered;
      stats_.pairs_refined += s.pairs_refined;
      stats_.thin_faces += s.thin_faces;
      stats_.pairs_outside_view += s.pairs_outside_view;
      stats_.cull_seconds += s.cull_seconds;
      stats_.submit_seconds += s.submit_seconds;
      stats_.wait_seconds += s.wait_seconds;
      stats_.decide_seconds += s.decide_seconds;
      stats_.refine_seconds += s.refine_seconds;
    }
    stats_.contexts = static_cast<int>(n);
    stats_.seconds = seconds_since(t0);
  }

 private:
  EglOptions options_;
  Mesh mesh_;
  TriangleGrid grid_;
  std::vector<std::unique_ptr<egl::Renderer>> renderers_;
  std::vector<Index> own_face_;     // per sample of the current call
  std::vector<std::uint8_t> used_;  // per sample: named by the current call's candidates
  mutable std::mutex mutex_;
  EglStats stats_;
};

}  // namespace

std::unique_ptr<OcclusionBackend> make_egl_backend(const Mesh& occluders, const EglOptions& options) {
  std::string error;
  if (!options.validate(&error)) throw usage_error("EGL options: " + error);
  return std::make_unique<EglBackend>(occluders, options);
}

bool egl_display_available(std::string* why, const EglOptions& options) {
  try {
    egl::DisplayRef display(options);
    return true;
  } catch (const Error& e) {
    if (why) *why = e.what();
    return false;
  }
}

std::string egl_renderer_description(const EglOptions& options) {
  std::string error;
  if (!options.validate(&error)) throw usage_error("EGL options: " + error);
  return egl::Context(options).description();
}

EglStats egl_last_stats(const OcclusionBackend& backend) {
  if (const auto* egl = dynamic_cast<const EglBackend*>(&backend)) return egl->last_stats();
  return {};
}

}  // namespace sprayplan
