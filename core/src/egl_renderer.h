#pragma once
// One GL context that renders gun views in batches and decides their candidate pairs (internal
// to core/; egl_renderer.cpp describes a batch). The EGL backend holds one per thread; they
// share the triangle grid read-only and take guns from one counter.

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "sprayplan/mesh.h"
#include "sprayplan/visibility.h"
#include "sprayplan/visibility_egl.h"
#include "triangle_grid.h"
#include "visibility_egl_context.h"

namespace sprayplan::egl {

class Renderer {
 public:
  /// `mesh` and `grid` must outlive the renderer. Throws Error(kEnvironment) when the context
  /// or a GL object cannot be made.
  Renderer(const Mesh& mesh, const TriangleGrid& grid, const EglOptions& options);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const Context& context() const;
  /// The counters of this renderer's part of the last run().
  const EglStats& stats() const;

  /// Decides the candidates of the guns it takes from `next_gun` until none is left, writing
  /// visible[p] for their pairs only (so renderers on other threads never touch the same bytes).
  /// own_face[i]: sample i's own face (TriangleGrid::nearest_face), or -1.
  void run(const Points& gun_positions, const Points& gun_axes, const Points& sample_positions,
           const std::vector<Index>& own_face, const PairSet& candidates, double hit_tolerance_mm,
           std::vector<std::uint8_t>& visible, std::atomic<Index>& next_gun);

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sprayplan::egl
