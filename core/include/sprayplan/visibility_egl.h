#pragma once
// Occlusion by off-screen rendering through EGL (paper §4.2), behind the same OcclusionBackend
// interface as Embree (visibility.h). Headless: an EGL device display (a hardware device when
// one exists) or Mesa's surfaceless platform, a desktop OpenGL ≥ 4.3 core context and no window
// or X server. On machines without a GPU it runs on Mesa's llvmpipe.
//
// Method (docs/visibility-egl.md argues each choice): the paper's item buffer. Every gun renders
// the face ids of the workpiece into its own tile of a large framebuffer, the depth buffer
// keeping the nearest face, looking along its axis with a square view just wide enough for all
// its candidates; only the triangles near that view are drawn (a uniform grid over the
// triangles), and of closed solids only the faces turned towards the gun. For every candidate
// the owners of the 2 × 2 pixel centres around its exact position are read back, and the CPU
// judges the pair from them in double precision: an owner that the segment from the gun to the
// sample crosses proves it occluded; the sample's own face or a face sharing a vertex with it,
// or a surface lying deeper than the sample, at all four centres means visible; anything else
// (an occluder's edge within a pixel, a foreign surface touching the sample's own) is decided
// exactly against the view's triangles. There is no depth bias: the sample's own surface is
// recognised by its id, not by its depth, so a back side seen at a grazing angle cannot leak
// through. One read-back of the owners serves a batch of hundreds of views.
//
// Threads: a backend owns EglOptions::threads GL contexts (by default one per OpenMP thread); a
// test() call renders with all of them at once, one thread each, the calling thread included,
// each context made current only on its thread and only for the call (the caller's current
// context, if any, is restored). Calls on one backend object are serialised by a mutex, so
// sharing one backend is safe; separate backends — one per worker thread, with threads = 1 —
// run concurrently. The EGL display is shared by all backends of the process and terminated
// when the last one is destroyed. Every GL and EGL object is released in the destructor;
// buffers grow to the largest batch and are then reused. The library prints nothing.

#include <cstdint>
#include <memory>
#include <string>

#include "sprayplan/mesh.h"
#include "sprayplan/visibility.h"

namespace sprayplan {

struct EglOptions {
  /// Which EGL platform to open. kAuto: an EGL device (EGL_EXT_platform_device; the first
  /// hardware device, else the first device), falling back to Mesa's surfaceless platform.
  enum class Platform { kAuto, kDevice, kSurfaceless };
  Platform platform = Platform::kAuto;
  /// With kAuto or kDevice: the index into eglQueryDevicesEXT's list to use; -1 chooses as
  /// kAuto says. An index past the end fails (kEnvironment), it does not fall back.
  int device_index = -1;

  /// Side of one view's square image, pixels. Pairs within about a pixel of an occluder's edge
  /// are ambiguous and decided exactly on the CPU, so this sets how many pairs that is (fewer
  /// with more pixels) against the raster cost per view, not the accuracy. 64 equals llvmpipe's
  /// bin size, so each view is one rasteriser task. Allowed: [16, 1024].
  int tile_px = 64;
  /// Side of the square depth framebuffer whose tiles hold one batch of views, pixels; a
  /// multiple of tile_px. (atlas_px / tile_px)² views share one read-back. Allowed:
  /// [tile_px, 8192].
  int atlas_px = 1024;
  /// Widest view half-angle rendered, degrees. A candidate farther off the axis than this (seen
  /// from the gun's current position) is decided on the CPU by exact segment tests against the
  /// nearby triangles instead. Allowed: (0, 75].
  double max_half_angle_deg = 60;
  /// Near plane, mm from the gun. The depth is reversed-Z floating point, whose relative
  /// precision (~1e-7) does not depend on the near plane, so it can sit this close: a gun that has
  /// just crossed a wall (smoothed directions at an inner corner do that) still sees the wall,
  /// as the ray casters do. Candidates nearer than 4·near_mm are decided on the CPU.
  /// Allowed: (0, 10].
  double near_mm = 1e-3;
  /// Cell size of the uniform grid over the triangles used to cull each view, mm; 0 chooses
  /// twice the mean edge length (bounded so the grid stays under ~2 million cells).
  /// Allowed: 0 or [0.01, 1e5].
  double cull_cell_mm = 0;
  /// GL contexts (and threads) a test() call renders with, each taking guns from a shared
  /// queue; 0: as many as OpenMP threads (OMP_NUM_THREADS, else the cores), like the Embree
  /// backend. On llvmpipe each thread's own work — culling, and the vertex processing and
  /// triangle binning that llvmpipe does in the submitting thread — is most of the cost, so
  /// contexts scale it with the cores. A worker process with one backend per worker thread sets
  /// 1. Each context also starts llvmpipe's rasteriser threads (LP_NUM_THREADS, default: the
  /// cores). Allowed: [0, 64].
  int threads = 0;

  /// True when every field is valid; otherwise false, and `error` (if not null) names the bad
  /// field and why.
  bool validate(std::string* error) const;
};

/// Counters of one test() call of an EGL backend (for benchmarks and reports).
struct EglStats {
  int contexts = 0;                     // GL contexts (threads) that rendered
  std::int64_t views = 0;               // guns rendered (guns with a renderable candidate)
  std::int64_t batches = 0;             // framebuffer fills, each with one read-back
  std::int64_t triangles_drawn = 0;     // after culling, over all views
  std::int64_t pairs_rendered = 0;      // candidates judged from the item buffer
  std::int64_t pairs_refined = 0;       // ... of those, not settled by their pixels' owners: exact test
  std::int64_t thin_faces = 0;          // over all views: faces thinner than 2 px in the image, tested exactly
  std::int64_t pairs_outside_view = 0;  // candidates too far off the axis or too near: exact test
  // Seconds summed over the contexts' threads:
  double cull_seconds = 0;    // view set-up, triangle culling, exact tests outside views
  double submit_seconds = 0;  // GL calls (llvmpipe transforms and bins triangles here)
  double wait_seconds = 0;    // waiting for the rasteriser and reading the flags back
  double decide_seconds = 0;  // judging pairs from their pixels' owners
  double refine_seconds = 0;  // exact tests of the pairs the owners did not settle
  double seconds = 0;         // the whole call, wall clock
};

/// An EGL backend rendering `occluders` (the whole workpiece; copied to the GPU once).
/// Throws Error(kEnvironment) with one line saying what failed — no EGL display, no suitable
/// OpenGL context, a missing extension, a shader the driver rejects — when EGL cannot serve.
/// Expects options that validate() (throws Error(kUsage) with validate's message otherwise).
std::unique_ptr<OcclusionBackend> make_egl_backend(const Mesh& occluders, const EglOptions& options = {});

/// True when an EGL display with the chosen platform can be opened and initialised (no context
/// is made); otherwise false and `why` (if not null) says why, in one line. For skipping tests.
bool egl_display_available(std::string* why = nullptr, const EglOptions& options = {});

/// The renderer a backend made with these options would get, e.g. "OpenGL 4.5 (Core Profile)
/// Mesa 22.3.6, llvmpipe (LLVM 15.0.6, 256 bits), EGL 1.5 Mesa Project, device 0 of 1
/// (software)", by opening a context and closing it again; for `sprayplan --version`. Throws as
/// make_egl_backend does.
std::string egl_renderer_description(const EglOptions& options = {});

/// The counters of the last test() call of `backend` if it was made by make_egl_backend, else
/// all zeros.
EglStats egl_last_stats(const OcclusionBackend& backend);

}  // namespace sprayplan
