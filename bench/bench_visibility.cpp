// Visibility on the paper's B-pillar (§6: 48,064 triangles, 18,123 samples, 14,612 guns; its
// visibility took 32 s on an ATI Radeon X800 XL): candidate query, Embree occlusion and EGL
// occlusion timed separately, with guns per second, pairs, agreement and thread counts.
//
//   bench_visibility [--strip MM] [--tile PX] [--atlas PX] [--repeat N]
//
// --strip: width of the virtual boundary strip for gun base points (default 0: the workpiece
// alone, which gives the paper's gun count; the planner's default is the footprint radius,
// 16.15 mm). Prints figures only; asserts nothing.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "sprayplan/error.h"
#include "sprayplan/guns.h"
#include "sprayplan/sampling.h"
#include "sprayplan/shapes.h"
#include "sprayplan/visibility.h"
#include "sprayplan/visibility_egl.h"

using namespace sprayplan;
using Clock = std::chrono::steady_clock;

namespace {

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// |a \ b| over all guns.
std::int64_t missing(const PairSet& a, const PairSet& b) {
  std::int64_t n = 0;
  std::vector<Index> out;
  for (Index j = 0; j < a.num_guns(); ++j) {
    out.clear();
    std::set_difference(a.samples.begin() + a.offsets[j], a.samples.begin() + a.offsets[j + 1],
                        b.samples.begin() + b.offsets[j], b.samples.begin() + b.offsets[j + 1], std::back_inserter(out));
    n += static_cast<std::int64_t>(out.size());
  }
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  double strip_mm = 0;
  EglOptions egl_options;
  int repeat = 3;
  for (int k = 1; k + 1 < argc; k += 2) {
    if (!std::strcmp(argv[k], "--strip")) strip_mm = std::atof(argv[k + 1]);
    else if (!std::strcmp(argv[k], "--tile")) egl_options.tile_px = std::atoi(argv[k + 1]);
    else if (!std::strcmp(argv[k], "--atlas")) egl_options.atlas_px = std::atoi(argv[k + 1]);
    else if (!std::strcmp(argv[k], "--repeat")) repeat = std::max(1, std::atoi(argv[k + 1]));
    else {
      std::fprintf(stderr, "usage: bench_visibility [--strip MM] [--tile PX] [--atlas PX] [--repeat N]\n");
      return 2;
    }
  }

  auto t0 = Clock::now();
  const Mesh mesh = generate_shape(Shape::kBpillar);
  const MeshTopology topo = build_topology(mesh);
  TurkOptions turk;
  turk.spacing_mm = 4.2;
  const SurfacePoints samples = distribute_points(mesh, topo, turk);
  const GunSurface surface = build_gun_surface(mesh, topo, strip_mm);
  turk.spacing_mm = 4.7;
  turk.seed = 2;
  const SurfacePoints base = distribute_points(surface.mesh, surface.topology, turk);
  const Points dir = interpolate_directions(surface, base);
  const Eigen::VectorXd d = Eigen::VectorXd::Constant(base.size(), 48.75);
  const Index guns = static_cast<Index>(base.size());
  std::printf("bpillar: %d triangles, %d samples (4.2 mm), %d guns (4.7 mm, strip %.2f mm), d = 48.75 mm; set-up %.1f s\n",
              mesh.num_faces(), samples.size(), guns, strip_mm, since(t0));

  const char* lp = std::getenv("LP_NUM_THREADS");
  const unsigned cores = std::thread::hardware_concurrency();
  std::printf("threads: OpenMP (candidates, Embree) %d; llvmpipe LP_NUM_THREADS=%s -> %s rasteriser threads; %u cores\n",
              omp_get_max_threads(), lp ? lp : "(unset)",
              lp ? lp : ("default " + std::to_string(std::min(cores, 16u))).c_str(), cores);

  const VisibilityOptions opt;
  const SampleIndex index(samples.position, samples.normal);
  auto embree = make_embree_backend(mesh);
  std::printf("embree: %s\n", embree->description().c_str());

  PairSet pe;
  VisibilitySummary se;
  double best_cand = 1e30, best_embree = 1e30;
  for (int r = 0; r < repeat; ++r) {
    pe = compute_visibility(index, base.position, dir, d, opt, *embree, &se);
    best_cand = std::min(best_cand, se.candidate_seconds);
    best_embree = std::min(best_embree, se.occlusion_seconds);
  }
  std::printf("candidates: %lld pairs (%.1f a gun) in %.3f s (%.0f guns/s)\n", static_cast<long long>(se.candidates),
              double(se.candidates) / guns, best_cand, guns / best_cand);
  std::printf("embree occlusion: %lld visible in %.3f s = %.0f guns/s (%.1f Mrays/s)\n",
              static_cast<long long>(se.visible), best_embree, guns / best_embree, se.candidates / best_embree * 1e-6);

  std::unique_ptr<OcclusionBackend> egl;
  t0 = Clock::now();
  try {
    egl = make_egl_backend(mesh, egl_options);
  } catch (const Error& e) {
    std::printf("egl: unavailable: %s\n", e.what());
    return 0;
  }
  std::printf("egl: %s (backend made in %.3f s)\n", egl->description().c_str(), since(t0));
  PairSet pg;
  VisibilitySummary sg;
  double best_egl = 1e30;
  EglStats best_stats;
  for (int r = 0; r < repeat; ++r) {
    pg = compute_visibility(index, base.position, dir, d, opt, *egl, &sg);
    const EglStats st = egl_last_stats(*egl);
    std::printf("  egl run %d: %.3f s (cull %.3f, submit %.3f, wait %.3f, refine %.3f)\n", r + 1, sg.occlusion_seconds,
                st.cull_seconds, st.submit_seconds, st.wait_seconds, st.refine_seconds);
    if (sg.occlusion_seconds < best_egl) {
      best_egl = sg.occlusion_seconds;
      best_stats = st;
    }
  }
  const EglStats& st = best_stats;
  std::printf("egl occlusion: %lld visible in %.3f s = %.0f guns/s; %lld views in %lld batches, %.0f triangles a view, "
              "%lld pairs rendered, %lld refined exactly (%.3f %%), %lld outside views\n",
              static_cast<long long>(sg.visible), best_egl, guns / best_egl, static_cast<long long>(st.views),
              static_cast<long long>(st.batches), st.views ? double(st.triangles_drawn) / double(st.views) : 0.0,
              static_cast<long long>(st.pairs_rendered), static_cast<long long>(st.pairs_refined),
              st.pairs_rendered ? 100.0 * double(st.pairs_refined) / double(st.pairs_rendered) : 0.0,
              static_cast<long long>(st.pairs_outside_view));

  const std::int64_t embree_only = missing(pe, pg), egl_only = missing(pg, pe);
  const std::int64_t occluded = se.candidates - se.visible;
  std::printf("agreement: %.4f %% of candidate pairs (%lld only Embree-visible, %lld only EGL-visible); %.4f %% of the "
              "%lld Embree-occluded pairs occluded in EGL\n",
              100.0 * (1 - double(embree_only + egl_only) / double(std::max<std::int64_t>(1, se.candidates))),
              static_cast<long long>(embree_only), static_cast<long long>(egl_only),
              100.0 * (1 - double(egl_only) / double(std::max<std::int64_t>(1, occluded))), static_cast<long long>(occluded));
  std::printf("paper (ATI Radeon X800 XL, 2009): 14,612 guns in 32 s = %.0f guns/s; here: candidates + EGL %.2f s "
              "(%.0fx), candidates + Embree %.2f s (%.0fx)\n",
              14612 / 32.0, best_cand + best_egl, 32.0 / (best_cand + best_egl) * guns / 14612.0, best_cand + best_embree,
              32.0 / (best_cand + best_embree) * guns / 14612.0);
  return 0;
}
