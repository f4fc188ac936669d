// Visibility on the paper's B-pillar (§6: 48,064 triangles, 18,123 samples, 14,612 guns; its
// visibility took 32 s on an ATI Radeon X800 XL): candidate query, Embree occlusion and EGL
// occlusion timed separately, with guns per second, pairs, agreement and thread counts.
//
//   bench_visibility [--strip MM] [--tile PX] [--atlas PX] [--contexts N] [--repeat N]
//
// --strip: width of the virtual boundary strip for gun base points (default 0: the workpiece
// alone, which gives the paper's gun count; the planner's default is the footprint radius,
// 16.15 mm). --contexts: EglOptions::threads (default 0: one GL context per OpenMP thread).
// Prints figures only; asserts nothing.
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "sprayplan/coating.h"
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

/// CPU seconds of the whole process so far (every thread, llvmpipe's rasterisers included).
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

/// Peak resident memory of the process, MiB.
double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024;
}

/// |a \ b| over all guns; `weighted` counts those of them that face the gun and lie in its cone
/// at its current position (f > 0 there: the pairs that change a thickness now).
std::int64_t missing(const PairSet& a, const PairSet& b, const SurfacePoints& samples, const Points& g,
                     const Points& dir, double cos_gamma, std::int64_t* weighted) {
  std::int64_t n = 0;
  std::vector<Index> out;
  for (Index j = 0; j < a.num_guns(); ++j) {
    out.clear();
    std::set_difference(a.samples.begin() + a.offsets[j], a.samples.begin() + a.offsets[j + 1],
                        b.samples.begin() + b.offsets[j], b.samples.begin() + b.offsets[j + 1],
                        std::back_inserter(out));
    n += static_cast<std::int64_t>(out.size());
    for (Index i : out) {
      const Eigen::Vector3d r = samples.position.row(i) - g.row(j);
      const double len = r.norm();
      if (-r.dot(samples.normal.row(i)) > 0 && -r.dot(dir.row(j)) >= cos_gamma * len) ++*weighted;
    }
  }
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  double strip_mm = 0;
  EglOptions egl_options;
  int repeat = 3;
  for (int k = 1; k + 1 < argc; k += 2) {
    if (!std::strcmp(argv[k], "--strip"))
      strip_mm = std::atof(argv[k + 1]);
    else if (!std::strcmp(argv[k], "--tile"))
      egl_options.tile_px = std::atoi(argv[k + 1]);
    else if (!std::strcmp(argv[k], "--atlas"))
      egl_options.atlas_px = std::atoi(argv[k + 1]);
    else if (!std::strcmp(argv[k], "--repeat"))
      repeat = std::max(1, std::atoi(argv[k + 1]));
    else if (!std::strcmp(argv[k], "--contexts"))
      egl_options.threads = std::atoi(argv[k + 1]);
    else {
      std::fprintf(stderr,
                   "usage: bench_visibility [--strip MM] [--tile PX] [--atlas PX] [--contexts N] [--repeat N]\n");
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
  std::printf(
      "bpillar: %d triangles, %d samples (4.2 mm), %d guns (4.7 mm, strip %.2f mm), d = 48.75 mm; set-up %.1f s\n",
      mesh.num_faces(), samples.size(), guns, strip_mm, since(t0));

  if (std::FILE* f = std::fopen("/proc/loadavg", "r")) {
    char load[128] = {};
    if (std::fgets(load, sizeof load, f)) std::printf("load average at start (other work on this machine): %s", load);
    std::fclose(f);
  }
  const char* lp = std::getenv("LP_NUM_THREADS");
  const unsigned cores = std::thread::hardware_concurrency();
  std::printf(
      "threads: OpenMP (candidates, Embree) %d; llvmpipe LP_NUM_THREADS=%s -> %s rasteriser threads; %u cores\n",
      omp_get_max_threads(), lp ? lp : "(unset)", lp ? lp : ("default " + std::to_string(std::min(cores, 16u))).c_str(),
      cores);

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
    std::printf("egl: not run: %s\n", e.what());
    return 0;
  }
  std::printf("egl: %s (backend made in %.3f s)\n", egl->description().c_str(), since(t0));
  PairSet pg;
  VisibilitySummary sg;
  double best_egl = 1e30;
  EglStats best_stats;
  for (int r = 0; r < repeat; ++r) {
    const double cpu0 = cpu_seconds();
    pg = compute_visibility(index, base.position, dir, d, opt, *egl, &sg);
    const double cpu = cpu_seconds() - cpu0;
    const EglStats st = egl_last_stats(*egl);
    std::printf(
        "  egl run %d: %.3f s wall, %.3f s CPU (cull %.3f, submit %.3f, wait %.3f, decide %.3f, refine %.3f); peak RSS "
        "%.0f MiB\n",
        r + 1, sg.occlusion_seconds, cpu, st.cull_seconds, st.submit_seconds, st.wait_seconds, st.decide_seconds,
        st.refine_seconds, peak_rss_mib());
    if (sg.occlusion_seconds < best_egl) {
      best_egl = sg.occlusion_seconds;
      best_stats = st;
    }
  }
  const EglStats& st = best_stats;
  std::printf(
      "egl occlusion: %lld visible in %.3f s = %.0f guns/s; %lld views in %lld batches, %.0f triangles a view, "
      "%lld pairs rendered, %lld refined exactly (%.3f %%), %lld outside views, %.1f thin faces a view\n",
      static_cast<long long>(sg.visible), best_egl, guns / best_egl, static_cast<long long>(st.views),
      static_cast<long long>(st.batches), st.views ? double(st.triangles_drawn) / double(st.views) : 0.0,
      static_cast<long long>(st.pairs_rendered), static_cast<long long>(st.pairs_refined),
      st.pairs_rendered ? 100.0 * double(st.pairs_refined) / double(st.pairs_rendered) : 0.0,
      static_cast<long long>(st.pairs_outside_view), st.views ? double(st.thin_faces) / double(st.views) : 0.0);

  const Points gpos = gun_positions(base.position, dir, d);
  const double cos_gamma = std::cos(opt.opening_angle_deg * 3.14159265358979323846 / 180);
  std::int64_t weighted = 0;
  const std::int64_t embree_only = missing(pe, pg, samples, gpos, dir, cos_gamma, &weighted);
  const std::int64_t egl_only = missing(pg, pe, samples, gpos, dir, cos_gamma, &weighted);
  const std::int64_t occluded = se.candidates - se.visible;
  std::printf(
      "agreement: %.4f %% of candidate pairs (%lld only Embree-visible, %lld only EGL-visible); %.4f %% of the "
      "%lld Embree-occluded pairs occluded in EGL\n",
      100.0 * (1 - double(embree_only + egl_only) / double(std::max<std::int64_t>(1, se.candidates))),
      static_cast<long long>(embree_only), static_cast<long long>(egl_only),
      100.0 * (1 - double(egl_only) / double(std::max<std::int64_t>(1, occluded))), static_cast<long long>(occluded));
  std::printf(
      "  of the %lld disagreeing pairs, %lld face the gun inside its cone at d = 48.75 mm (the rest carry no "
      "spray now: back-facing or outside the current cone)\n",
      static_cast<long long>(embree_only) + static_cast<long long>(egl_only), static_cast<long long>(weighted));
  // Thickness from either pair set, every gun spraying 0.4 s (about the paper's mean time).
  const GunState state{base.position, dir, d, Eigen::VectorXd::Constant(guns, 0.4)};
  const DepositionModel model;
  const Eigen::VectorXd te = simulate_thickness(model, samples.position, samples.normal, state, pe);
  const Eigen::VectorXd tg = simulate_thickness(model, samples.position, samples.normal, state, pg);
  Index close = 0;
  double worst = 0;
  for (Index i = 0; i < te.size(); ++i) {
    const double rel = te[i] > 0 ? std::abs(tg[i] - te[i]) / te[i] : (tg[i] > 0 ? 1.0 : 0.0);
    close += rel < 0.01;
    worst = std::max(worst, rel);
  }
  std::printf(
      "thickness (t = 0.4 s, d = 48.75 mm): EGL within 1 %% of Embree at %.3f %% of %d samples, worst %.2f %%\n",
      100.0 * close / double(te.size()), static_cast<int>(te.size()), 100 * worst);
  std::printf(
      "paper (ATI Radeon X800 XL, 2009): 14,612 guns in 32 s = %.0f guns/s; here: candidates + EGL %.2f s "
      "(%.0fx), candidates + Embree %.2f s (%.0fx)\n",
      14612 / 32.0, best_cand + best_egl, 32.0 / (best_cand + best_egl) * guns / 14612.0, best_cand + best_embree,
      32.0 / (best_cand + best_embree) * guns / 14612.0);
  return 0;
}
