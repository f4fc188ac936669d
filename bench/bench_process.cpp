// The process inputs of issue 14, in figures (docs/calibration.md):
//  1. calibration on synthetic panels (the planner's own deposition model, 1 % gauge noise):
//     the profile error against the truth (% of its peak), Q's error, γ and its range;
//  2. a door skin with a masked handle pocket: the pocket's deposit, the errors beyond the ramp
//     band and inside it, the tolerance band shares;
//  3. a fixture keep-out box over a plate: guns inside it (none), re-aimed and dropped guns.
// Usage: bench_process [--seeds N] [--masks-only] [--rim-spacing F (default: MaskOptions's)] [--levels N]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "../tests/panels.h"
#include "../tests/test_meshes.h"
#include "sprayplan/keep_out.h"
#include "sprayplan/planner.h"

using namespace sprayplan;

namespace {

struct Shape {
  const char* name;
  double gamma_deg;
  std::function<double(double)> h;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void calibration_figures(int seeds) {
  const std::vector<Shape> shapes = {
      {"beta3", 18.33, [](double u) { return std::pow(1 - u * u, 2); }},
      {"flat_top", 22, [](double u) { return std::pow(1 - std::pow(u, 4), 2); }},
      {"gaussian", 15, [](double u) { return std::exp(-u * u / 0.2) * std::pow(1 - u * u, 2); }},
      {"hollow_cone", 25, [](double u) { return (0.35 + u * u) * std::pow(1 - u * u, 2); }},
  };
  const DepositionModel zeta;
  std::printf(
      "1. calibration, 1 %% noise of the peak, h 40 mm; stripe and radial spot readings every 0.1 mm, spot grid every "
      "1 mm\n");
  std::printf("%-12s %-12s %10s %10s %9s %18s %10s %8s\n", "profile", "readings", "H err %pk", "Q err %", "gamma",
              "gamma range", "RMS %pk", "s");
  for (const Shape& sh : shapes)
    for (int kind = 0; kind < 3; ++kind) {
      double worst_h = 0, worst_q = 0, rms = 0, secs = 0;
      double g = 0, lo = 1e9, hi = 0;
      for (int seed = 1; seed <= seeds; ++seed) {
        const DepositionModel truth = test::model_with_profile(sh.gamma_deg, 56, sh.h);
        test::PanelSetup s;
        s.seed = static_cast<std::uint32_t>(seed);
        s.centre_mm = kind == 1 ? 0.0 : 1.3;
        if (kind == 2) s.spacing_mm = 1.0;
        const PanelKind k = kind == 0 ? PanelKind::kStripe : PanelKind::kSpot;
        const PanelMeasurements r = test::synthetic_panel(truth, k, kind == 2, s);
        CalibrationOptions o;
        o.distance_mm = s.distance_mm, o.speed_mm_per_s = s.speed_mm_per_s, o.time_s = s.time_s;
        const auto t0 = std::chrono::steady_clock::now();
        const CalibrationResult fit = calibrate(r, o, zeta);
        secs += seconds_since(t0);
        worst_h = std::max(worst_h, test::profile_error_of_peak(fit, truth));
        worst_q = std::max(worst_q, std::abs(fit.flow_rate_mm3_per_s / 56 - 1));
        rms = std::max(rms, fit.residual_rms_mm / fit.peak_mm);
        g += fit.opening_angle_deg / seeds;
        lo = std::min(lo, fit.opening_angle_lo_deg), hi = std::max(hi, fit.opening_angle_hi_deg);
      }
      char range[64];
      std::snprintf(range, sizeof range, "[%.1f, %.1f] (%.2f)", lo, hi, sh.gamma_deg);
      std::printf("%-12s %-12s %10.2f %10.2f %9.2f %18s %10.2f %8.3f\n", sh.name,
                  kind == 0   ? "stripe"
                  : kind == 1 ? "spot radial"
                              : "spot grid",
                  100 * worst_h, 100 * worst_q, g, range, 100 * rms, secs / seeds);
    }
  std::printf(
      "   (worst over %d seeds; gamma: mean of the fits, range: union of the 95 %% ranges, truth in brackets)\n\n",
      seeds);
}

void mask_figures(double rim_on, int levels) {
  const Mesh door = test::door_skin_with_pocket();
  Mesh plain = door;
  plain.vertex_mask.resize(0);
  PlanOptions base;
  base.mask.tolerance_um = 20;
  base.tolerance_pct = 5;
  if (levels > 0) base.levels = levels;
  const PlanResult u = plan(plain, base);
  std::printf(
      "2. door skin 240 x 160 mm, bowed (R 1.5 m), handle pocket 80 x 36 mm, 8 mm deep, masked; mask tolerance 20 "
      "um\n");
  // Without the rim row (rim_spacing 0: the objective sees the Turk samples only) and with it
  // (the default): the dense set is what judges the rim.
  for (double rim : {0.0, rim_on}) {
    PlanOptions o = base;
    o.mask.rim_spacing = rim;
    const auto t0 = std::chrono::steady_clock::now();
    const PlanResult r = plan(door, o);
    const double secs = seconds_since(t0);
    std::printf("   rim row %s: %d masked samples on the rim, %.2f mm apart\n", rim > 0 ? "on" : "off",
                r.mask_rim_samples, rim * o.sample_spacing_mm);
    for (const auto* e : {&r.samples, &r.dense}) {
      const char* set = e == &r.samples ? "samples" : "dense";
      std::printf(
          "   %-7s pocket: %d points, deposit mean %.2f um, p95 %.2f um, max %.2f um, share above tolerance %.2f %%\n",
          set, e->mask.points, e->mask.mean_um, e->mask.p95_um, e->mask.max_um, 100 * e->mask.above_tolerance);
      std::printf(
          "   %-7s beyond the ramp band (%.1f mm from the rim): mean %.3f %%, max %.3f %% (%d points); all coated: "
          "mean %.3f %%, max %.2f %%\n",
          set, o.mask_band_mm(), 100 * e->beyond_mask_band.mean_abs_rel_error,
          100 * e->beyond_mask_band.max_abs_rel_error, e->beyond_mask_band.count, 100 * e->all.mean_abs_rel_error,
          100 * e->all.max_abs_rel_error);
      std::printf("   %-7s within +-5 %%: %.1f %% of the coated area, above %.1f %%, below %.1f %%\n", set,
                  100 * e->band.inside, 100 * e->band.above, 100 * e->band.below);
    }
    std::printf("   guns removed from the pocket %d; masked plan %.1f s\n", r.guns_on_mask, secs);
  }
  std::printf("   the same door unmasked: dense mean %.3f %%, max %.3f %%; pocket mean deposit %.0f um\n\n",
              100 * u.dense.all.mean_abs_rel_error, 100 * u.dense.all.max_abs_rel_error, [&] {
                const auto m = masked_points(door, u.dense.points);
                double sum = 0;
                int n = 0;
                for (Index i = 0; i < u.dense.points.size(); ++i)
                  if (m[static_cast<size_t>(i)]) sum += 1e3 * u.dense.thickness_mm[i], ++n;
                return n ? sum / n : 0.0;
              }());
}

void keep_out_figures() {
  const Mesh plate = test::grid_plane(150, 150, 5);
  const std::string dir = std::filesystem::temp_directory_path().string() + "/sprayplan_bench_process";
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/fixture.json") << R"({"boxes": [{"min": [-25, -20, 20], "max": [25, 20, 80]}]})";
  const KeepOut box = KeepOut::load(dir + "/fixture.json");
  for (bool with : {false, true}) {
    PlanOptions o;
    if (with) o.keep_out = dir + "/fixture.json";
    const PlanResult r = plan(plate, o);
    const Points g = r.guns.positions();
    Index inside = 0, through = 0;
    for (Index j = 0; j < r.guns.size(); ++j) {
      inside += box.contains(g.row(j).transpose());
      through += box.entry(r.guns.base.row(j).transpose(), r.guns.direction.row(j).transpose(),
                           r.guns.distance_mm[j]) <= r.guns.distance_mm[j];
    }
    const AdmissibilitySummary& a = r.admissibility.back();
    std::printf(
        "3. plate 150 x 150 mm, fixture box 50 x 40 mm from 20 to 80 mm over it, %s: %d guns, %d inside the box, %d "
        "reaching through it; finest level dropped %d, re-aimed %d; dense mean %.3f %%, max %.2f %%\n",
        with ? "--keep-out" : "no keep-out", r.guns.size(), inside, through, a.dropped, a.reaimed,
        100 * r.dense.all.mean_abs_rel_error, 100 * r.dense.all.max_abs_rel_error);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 3;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--seeds") == 0) seeds = std::max(1, std::atoi(argv[i + 1]));
  bool masks_only = false;
  double rim = MaskOptions().rim_spacing;
  for (int i = 1; i < argc; ++i) masks_only |= std::strcmp(argv[i], "--masks-only") == 0;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--rim-spacing") == 0) rim = std::atof(argv[i + 1]);
  int levels = 0;  // the default
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--levels") == 0) levels = std::atoi(argv[i + 1]);
  if (!masks_only) calibration_figures(seeds);
  mask_figures(rim, levels);
  if (!masks_only) keep_out_figures();
  return 0;
}
