#include "plan_options.h"

#include <omp.h>

#include <algorithm>
#include <optional>
#include <sstream>

#include "sprayplan/error.h"

namespace sprayplan::cli {

namespace {

std::optional<double> unit_factor(const std::string& unit) {
  if (unit == "mm") return 1.0;
  if (unit == "cm") return 10.0;
  if (unit == "m") return 1000.0;
  if (unit == "in") return 25.4;
  return std::nullopt;
}

std::string number_text(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

}  // namespace

int max_threads() {
  // More threads than this only adds scheduling and per-thread buffers; far more fails to start
  // (thousands of stacks) or exhausts memory in per-thread scratch.
  return std::clamp(4 * omp_get_num_procs(), 4, 1024);
}

void add_model_options(CLI::App& app, PlanArguments& a) {
  PlanOptions& p = a.plan;
  app.add_option("--target", p.target_mm, "target thickness (mm) where the mesh has no per-vertex target_mm")
      ->capture_default_str();
  app.add_option("--sample-spacing", p.sample_spacing_mm, "sample spacing (mm): one sample per spacing²")
      ->capture_default_str();
  app.add_option("--distance-min", p.distance_min_mm, "smallest gun distance (mm)")->capture_default_str();
  app.add_option("--distance-max", p.distance_max_mm, "largest gun distance (mm)")->capture_default_str();
  app.add_option("--opening-angle", p.deposition.opening_angle_deg, "spray cone half-angle γ (degrees)")
      ->capture_default_str();
  app.add_option("--flow-rate", p.deposition.flow_rate_mm3_per_s, "volume flow rate Q (mm³/s)")->capture_default_str();
  app.add_option("--profile-csv", p.deposition.profile_csv, "spray profile table theta_deg,h (renormalised)");
  app.add_option("--efficiency-csv", p.deposition.efficiency_csv, "deposition efficiency table impact_deg,zeta");
  app.add_option("--visibility", p.visibility,
                 "visibility backend: embree (CPU ray casting) or egl (off-screen rendering)")
      ->capture_default_str();
  app.add_option("--seed", p.seed, "random seed of the point distributions")->capture_default_str();
  app.add_flag("--flip", p.flip, "coat the other side (after closed solids are turned outward)");
  app.add_flag("--keep-orientation{false}", p.orient,
               "keep the file's winding: no consistent re-winding, closed solids not turned outward");
  app.add_option("--crease-angle", p.crease_angle_deg,
                 "edges sharper than this (degrees) are creases: statistics are also given without a band "
                 "around them; 180: none")
      ->capture_default_str();
  app.add_option("--max-tilt", p.max_tilt_deg,
                 "tilt a gun with no room along its direction by up to this many degrees; 0: drop it")
      ->capture_default_str();
  app.add_option("--warn-above", p.warn_above_pct, "warn when the interior maximum error exceeds this (percent)")
      ->capture_default_str();
  app.add_flag("--no-crease-guns{false}", p.crease_guns,
               "no extra guns along convex creases (by default one per gun spacing, aimed along the bisector)");
  app.add_flag("--no-crease-strips{false}", p.crease_strips,
               "no virtual strip beyond convex creases (by default each face continues past its edge, with guns, "
               "as at a boundary)");
  app.add_flag("--crease-directions", p.crease_directions,
               "stop the gun direction smoothing at convex creases also with --no-crease-strips (the crease "
               "strips stop it anyway)");
  app.add_option("--min-reach", p.min_reach_pct,
                 "a point is reachable when some admissible gun can coat it at this percentage of the rate "
                 "straight below a gun at mid distance (percent); 0: any deposit")
      ->capture_default_str();
  app.add_option("--neighbour-angle", p.neighbour_angle_deg,
                 "smoothness neighbours only among guns whose directions differ by less than this (degrees); "
                 "180: any, as the paper")
      ->capture_default_str();
  app.add_option("--clearance", p.clearance_mm,
                 "free radius around every gun position (mm): guns inside the part, behind walls or closer "
                 "than this are dropped or kept nearer")
      ->capture_default_str();
  app.add_option("--unit-scale", p.unit_scale, "factor from the file's units to mm")->capture_default_str();
  app.add_option("--units", p.units, "the file's length unit: mm, cm, m or in (--units m is --unit-scale 1000)")
      ->capture_default_str();
  app.add_option("--dense-factor", p.dense_factor,
                 "the independent evaluation set is this many times denser in spacing (0: none)")
      ->capture_default_str();
  app.add_option("--turk-iterations", p.turk_iterations, "repulsion rounds of Turk's point distribution")
      ->capture_default_str();
  app.add_option("--threads", a.threads, "OpenMP threads (0: all cores)")->capture_default_str();
  app.add_flag("-q,--quiet", a.quiet, "no progress display");
  add_process_options(app, p, a.process);
}

void add_solver_options(CLI::App& app, PlanArguments& a) {
  PlanOptions& p = a.plan;
  app.add_option("--gun-spacing", p.gun_spacing_mm, "gun spacing of the finest level (mm)")->capture_default_str();
  app.add_option("--levels", p.levels, "hierarchy levels (spacing × √2 per coarser level)")->capture_default_str();
  app.add_option("--cd", p.cd, "distance smoothness weight c_d (C_d = c_d / gap_mean)")->capture_default_str();
  app.add_option("--ct", p.ct, "time smoothness weight c_t (C_t = c_t / gap_mean)")->capture_default_str();
  app.add_option(
         "--solver", a.solver,
         "lbfgsb (quasi-Newton with bounds), gauss-newton (Gauss-Newton steps by conjugate gradients), descent (the "
         "paper's), none (initial cover)")
      ->capture_default_str();
  app.add_option("--max-iterations", p.max_iterations,
                 "iteration limit per solve (default: descent 500, lbfgsb 200, gauss-newton 20)");
  app.add_option("--coarse-iterations", p.coarse_max_iterations,
                 "iteration limit of the levels coarser than the finest (default: gauss-newton 5, the others "
                 "--max-iterations)");
  app.add_option("--wls-solver", a.wls_solver,
                 "minimiser of the weighted rounds: lbfgsb, gauss-newton, descent (default: lbfgsb after gauss-newton, "
                 "else --solver)");
  app.add_option("--cg-iterations", p.cg_max_iterations, "gauss-newton: conjugate gradients per step, at most")
      ->capture_default_str();
  app.add_option("--cg-tolerance", p.cg_tolerance,
                 "gauss-newton: relative residual that ends a step's conjugate gradients")
      ->capture_default_str();
  app.add_option("--wls-rounds", p.wls_rounds, "weighted least squares rounds on the finest level")
      ->capture_default_str();
  app.add_option("--wls-iterations", p.wls_max_iterations, "iteration limit per weighted round")->capture_default_str();
  app.add_option("--coarse-polish", p.coarse_polish_iterations,
                 "gauss-newton: L-BFGS-B iterations after it on each coarse level")
      ->capture_default_str();
  app.add_option("--wls-judge", p.wls_judge_factor,
                 "judge the weighted rounds on an independent point set of spacing sample-spacing / F; 0: at the "
                 "samples, as the paper")
      ->capture_default_str();
  app.add_option(
      "--relative-decrease", p.relative_decrease,
      "stop when Z fell by less than this (relative) over 10 iterations; default: descent 1e-7, lbfgsb 1e-5");
  app.add_option("--extend-boundary", p.extend_boundary_mm,
                 "width (mm) of the virtual strip beyond the boundary that carries guns; 0: none; default: the "
                 "footprint radius");
}

void add_distribution_options(CLI::App& app, PlanArguments& a, bool workers) {
  DistributionOptions& d = a.plan.distribution;
  if (workers)
    app.add_option("--workers", d.workers, "solve patches on this many in-process workers (no network, no DDS)");
  app.add_option("--patches", d.patches,
                 workers ? "cut the workpiece into this many patches (default: one per worker)"
                         : "cut the workpiece into this many patches (default: 1)");
  app.add_option("--overlap", d.overlap,
                 "patch overlap in visibility hops (1: the guns that see a patch and the samples they see)")
      ->capture_default_str();
  app.add_option("--global-iterations", d.global_iterations, "iterations of the final descent over all guns")
      ->capture_default_str();
  app.add_option("--reconcile", d.reconcile,
                 "what the final descent frees: all (every gun) or seam (the guns around the patch borders, the "
                 "rest fixed)")
      ->capture_default_str();
}

void finalise(PlanArguments& a) {
  const DistributionOptions& d = a.plan.distribution;
  if (d.workers < 0) throw usage_error("--workers must be >= 1, got " + std::to_string(d.workers));
  if (d.patches < 0) throw usage_error("--patches must be >= 1, got " + std::to_string(d.patches));
  const auto kind = parse_solver(a.solver);
  if (!kind) throw usage_error("--solver must be lbfgsb, gauss-newton, descent or none, got '" + a.solver + "'");
  a.plan.solver = *kind;
  if (!a.wls_solver.empty()) {
    const auto rounds = parse_solver(a.wls_solver);
    if (!rounds || *rounds == SolverKind::kNone)
      throw usage_error("--wls-solver must be lbfgsb, gauss-newton or descent, got '" + a.wls_solver + "'");
    a.plan.wls_solver = *rounds;
  }
  if (a.threads < 0 || a.threads > max_threads())
    throw usage_error("--threads must lie in [0, " + std::to_string(max_threads()) +
                      "] (0: all cores; at most 4 per hardware thread), got " + std::to_string(a.threads));
  if (a.threads > 0) omp_set_num_threads(a.threads);
  // --units and --unit-scale multiply, but a unit other than mm together with a factor other
  // than 1 is almost always one conversion given twice (--units m --unit-scale 1000 would make
  // a 6 m hull 6 km long): refused rather than guessed at.
  const auto factor = unit_factor(a.plan.units);
  if (!factor) throw usage_error("--units must be mm, cm, m or in, got '" + a.plan.units + "'");
  if (*factor != 1.0 && a.plan.unit_scale != 1.0)
    throw usage_error("--units " + a.plan.units + " and --unit-scale " + number_text(a.plan.unit_scale) +
                      " both convert the file's lengths: give one (--units " + a.plan.units + " is --unit-scale " +
                      number_text(*factor) + ")");
  a.plan.unit_scale *= *factor;
  finalise_process(a.plan, a.process);
  std::string why;
  if (!a.plan.validate(&why)) throw usage_error(why);
}

}  // namespace sprayplan::cli
