#include "sprayplan/planner.h"
#include "sprayplan/stopwatch.h"

#include <chrono>
#include <cmath>
#include <numbers>
#include <sstream>

#include "sprayplan/error.h"
#include "sprayplan/random.h"
#include "sprayplan/visibility_egl.h"

namespace sprayplan {

namespace {

// Streams of the one user seed: each point set draws from its own.
constexpr std::uint64_t kSampleStream = 1, kDenseStream = 2;

VisibilityOptions visibility_options(const PlanOptions& o, double d_min, double d_max) {
  VisibilityOptions v;
  v.distance_min_mm = d_min;
  v.distance_max_mm = d_max;
  v.opening_angle_deg = o.deposition.opening_angle_deg;
  return v;
}

Eigen::VectorXd targets_at(const Mesh& mesh, const SurfacePoints& pts, double constant) {
  return mesh.has_target() ? interpolate_vertex_field(mesh, pts, mesh.vertex_target_mm)
                           : Eigen::VectorXd::Constant(pts.size(), constant);
}

void notice(const ProgressFn& progress, const std::string& phase) {
  if (progress) progress({phase, 0, 0, 0, 0, 0, 0});
}

struct Timer {
  PlanResult& r;
  std::string name;
  Clock::time_point t0 = Clock::now();
  ~Timer() { r.timings_s.emplace_back(name, seconds_since(t0)); }
};

EvaluatedPoints make_point_set(const PlanResult& r, double spacing, std::uint64_t stream, int iterations) {
  EvaluatedPoints e;
  TurkOptions t;
  t.spacing_mm = spacing;
  t.seed = derive_seed(r.options.seed, stream);
  t.iterations = iterations;
  e.points = distribute_points(r.mesh, r.topology, t);
  e.target_mm = targets_at(r.mesh, e.points, r.options.target_mm);
  const double radius = r.options.footprint_radius_mm();
  e.boundary_distance_mm = boundary_distance(r.mesh, r.topology, e.points.position, radius);
  e.interior = interior_mask(e.boundary_distance_mm, radius);
  return e;
}

/// Coating, errors and statistics of a point set under the final guns, with the visibility at
/// the guns' final distances.
void evaluate_points(PlanResult& r, EvaluatedPoints& e, OcclusionBackend& backend, const VisibilityOptions& vis) {
  const SampleIndex index(e.points.position, e.points.normal);
  const PairSet pairs = compute_visibility(index, r.guns.base, r.guns.direction, r.guns.distance_mm, vis, backend);
  e.pairs = pairs.size();
  e.thickness_mm = simulate_thickness(*r.model, e.points.position, e.points.normal, r.guns, pairs);
  e.rel_error = relative_errors(e.thickness_mm, e.target_mm);
  e.all = error_stats(e.rel_error);
  e.inner = error_stats(e.rel_error, e.interior);
}

}  // namespace

void finish_plan(PlanResult& r, OcclusionBackend& backend, const ProgressFn& progress) {
  const PlanOptions& o = r.options;
  double d_lo = o.distance_min_mm, d_hi = o.distance_max_mm;
  if (r.guns.size() > 0) {
    // A given gun set may stand outside the planning range: widen the candidate cones to it.
    d_lo = std::min(d_lo, r.guns.distance_mm.minCoeff());
    d_hi = std::max(d_hi, r.guns.distance_mm.maxCoeff());
  }
  VisibilityOptions vis = visibility_options(o, std::max(d_lo, 1e-3), d_hi);
  vis.at_current_distance = true;  // the pair set of the finished cover, nothing more
  notice(progress, "final visibility and statistics");
  {
    Timer timer{r, "final visibility and simulation"};
    evaluate_points(r, r.samples, backend, vis);
  }
  if (o.dense_factor > 0) {
    notice(progress, "dense evaluation");
    Timer timer{r, "dense evaluation"};
    // A few repulsion rounds are enough here: the set measures between the samples, and its
    // evenness does not enter any sum the solver saw.
    r.dense = make_point_set(r, o.sample_spacing_mm / o.dense_factor, kDenseStream, 2);
    evaluate_points(r, r.dense, backend, vis);
  }
  {
    Timer timer{r, "vertex coating"};
    EvaluatedPoints v;
    v.points.position = r.mesh.vertices;
    v.points.normal = vertex_normals(r.mesh);
    const SampleIndex index(v.points.position, v.points.normal);
    const PairSet pairs = compute_visibility(index, r.guns.base, r.guns.direction, r.guns.distance_mm, vis, backend);
    r.vertex_thickness_mm = simulate_thickness(*r.model, v.points.position, v.points.normal, r.guns, pairs);
    r.vertex_target_mm =
        r.mesh.has_target() ? r.mesh.vertex_target_mm : Eigen::VectorXd::Constant(r.mesh.num_vertices(), o.target_mm);
    r.vertex_rel_error = relative_errors(r.vertex_thickness_mm, r.vertex_target_mm);
  }
  r.total_spray_time_s = r.guns.time_s.sum();
  const EvaluatedPoints& best = r.dense.points.size() > 0 ? r.dense : r.samples;
  r.deposited_volume_mm3 = best.points.size() > 0 ? best.thickness_mm.sum() * r.surface_area_mm2 / best.points.size() : 0;
  const double sprayed = r.model->flow_rate() * r.total_spray_time_s;
  r.transfer_efficiency = sprayed > 0 ? r.deposited_volume_mm3 / sprayed : 0;
}

namespace {

PlanResult start(Mesh mesh, const PlanOptions& o) {
  std::string why;
  if (!o.validate(&why)) throw usage_error("invalid plan options: " + why);
  PlanResult r;
  r.options = o;
  r.mesh = std::move(mesh);
  r.topology = build_topology(r.mesh);
  r.surface_area_mm2 = surface_area(r.mesh);
  r.model = std::make_shared<const DepositionModel>(o.deposition);
  return r;
}

}  // namespace

bool PlanOptions::validate(std::string* error) const {
  std::ostringstream why;
  std::string inner;
  auto positive = [&](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v)) {
      why << name << " must be a positive finite number, got " << v;
      return false;
    }
    return true;
  };
  if (!positive(target_mm, "target_mm") || !positive(sample_spacing_mm, "sample_spacing_mm") ||
      !positive(gun_spacing_mm, "gun_spacing_mm") || !positive(distance_min_mm, "distance_min_mm")) {
  } else if (!(distance_max_mm >= distance_min_mm) || !std::isfinite(distance_max_mm)) {
    why << "distance_max_mm must be >= distance_min_mm (" << distance_min_mm << "), got " << distance_max_mm;
  } else if (levels < 1 || levels > 8) {
    why << "levels must lie in [1, 8], got " << levels;
  } else if (!deposition.validate(&inner)) {
    why << "deposition." << inner;
  } else if (gun_spacing_mm * std::pow(std::sqrt(2.0), levels - 1) > footprint_radius_mm() * (1 + 1e-12)) {
    why << "levels = " << levels << " makes the coarsest gun spacing "
        << gun_spacing_mm * std::pow(std::sqrt(2.0), levels - 1) << " mm, more than the footprint radius "
        << footprint_radius_mm() << " mm (SPEC §4: coarse footprints must still overlap); use fewer levels";
  } else if (!(cd >= 0) || !(ct >= 0) || !std::isfinite(cd) || !std::isfinite(ct)) {
    why << "cd and ct must be finite and >= 0, got " << cd << " and " << ct;
  } else if (wls_rounds < 0 || wls_rounds > 20) {
    why << "wls_rounds must lie in [0, 20], got " << wls_rounds;
  } else if (wls_max_iterations < 0) {
    why << "wls_max_iterations must be >= 0, got " << wls_max_iterations;
  } else if (!(relative_decrease < 1) || !std::isfinite(relative_decrease)) {
    why << "relative_decrease must be < 1 (negative: the solver's default), got " << relative_decrease;
  } else if (visibility != "embree" && visibility != "egl" && visibility != "brute-force") {
    why << "visibility must be embree or egl, got '" << visibility << "'";
  } else if (!std::isfinite(extend_boundary_mm)) {
    why << "extend_boundary_mm must be finite, got " << extend_boundary_mm;
  } else if (turk_iterations < 0 || turk_iterations > 10000) {
    why << "turk_iterations must lie in [0, 10000], got " << turk_iterations;
  } else if (!(dense_factor == 0 || (dense_factor >= 1 && dense_factor <= 8))) {
    why << "dense_factor must be 0 (off) or lie in [1, 8], got " << dense_factor;
  } else if (!positive(unit_scale, "unit_scale")) {
  }
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

double default_relative_decrease(SolverKind kind) {
  // SPEC §4 fixes 1e-7 for the paper's descent. L-BFGS-B reaches within 1 % of its converged
  // objective long before that (measured in docs/solvers.md), so it stops at 1e-5.
  return kind == SolverKind::kLbfgsb ? 1e-5 : 1e-7;
}

int default_max_iterations(SolverKind kind) {
  // SPEC §4: 500 for the descent. L-BFGS-B on the B-pillar's finest level is within 0.6 % of its
  // 500-iteration objective after 200 (docs/solvers.md).
  return kind == SolverKind::kLbfgsb ? 200 : 500;
}

double PlanOptions::footprint_radius_mm() const {
  return 0.5 * (distance_min_mm + distance_max_mm) * std::tan(deposition.opening_angle_deg * std::numbers::pi / 180);
}

HierarchyOptions PlanOptions::hierarchy() const {
  HierarchyOptions h;
  h.distance_min_mm = distance_min_mm;
  h.distance_max_mm = distance_max_mm;
  h.objective.cd = cd;
  h.objective.ct = ct;
  h.solver.kind = solver;
  h.solver.max_iterations = max_iterations >= 0 ? max_iterations : default_max_iterations(solver);
  h.solver.relative_decrease = relative_decrease >= 0 ? relative_decrease : default_relative_decrease(solver);
  h.wls_max_iterations = wls_max_iterations;
  h.wls_rounds = wls_rounds;
  return h;
}

std::unique_ptr<OcclusionBackend> make_occlusion_backend(const std::string& name, const Mesh& occluders, int threads) {
  if (name == "embree") return make_embree_backend(occluders);
  if (name == "brute-force") return make_brute_force_backend(occluders);
  if (name == "egl") {
    EglOptions egl;
    egl.threads = threads;
    return make_egl_backend(occluders, egl);
  }
  throw usage_error("unknown visibility backend '" + name + "' (embree or egl)");
}

PlanSetup prepare_plan(Mesh mesh, const PlanOptions& o, const ProgressFn& progress) {
  PlanSetup setup;
  setup.result = start(std::move(mesh), o);
  PlanResult& r = setup.result;
  {
    Timer timer{r, "visibility set-up"};
    setup.backend = make_occlusion_backend(o.visibility, r.mesh);
    r.visibility_backend = setup.backend->name();
    r.visibility_description = setup.backend->description();
  }
  notice(progress, "sampling");
  {
    Timer timer{r, "sampling"};
    r.samples = make_point_set(r, o.sample_spacing_mm, kSampleStream, o.turk_iterations);
  }
  notice(progress, "gun directions");
  GunSurface surface;
  {
    Timer timer{r, "directions"};
    r.strip_width_mm = o.strip_width_mm();
    surface = build_gun_surface(r.mesh, r.topology, r.strip_width_mm);
    r.strip_area_mm2 = surface.strip_area_mm2();
  }
  notice(progress, "gun levels");
  {
    Timer timer{r, "guns"};
    GunLayoutOptions g;
    g.finest_spacing_mm = o.gun_spacing_mm;
    g.levels = o.levels;
    g.seed = o.seed;
    g.turk.iterations = o.turk_iterations;
    g.finest_only = o.solver == SolverKind::kNone;
    setup.levels = make_gun_levels(surface, g);
    for (const GunLevel& l : setup.levels)
      if (l.size() > 0) r.level_sizes.push_back(l.size());
  }
  return setup;
}

PlanResult plan(Mesh mesh, const PlanOptions& o, const ProgressFn& progress) {
  PlanSetup setup = prepare_plan(std::move(mesh), o, progress);
  PlanResult& r = setup.result;
  const SampleIndex index(r.samples.points.position, r.samples.points.normal);
  const VisibilityOptions vis = visibility_options(o, o.distance_min_mm, o.distance_max_mm);
  double visibility_seconds = 0;
  const VisibilityFn visibility = [&](const Points& base, const Points& dir, const Eigen::VectorXd& d,
                                      VisibilitySummary* summary) {
    const auto t0 = Clock::now();
    PairSet p = compute_visibility(index, base, dir, d, vis, *setup.backend, summary);
    visibility_seconds += seconds_since(t0);
    return p;
  };
  {
    const auto t0 = Clock::now();
    notice(progress, "optimisation");
    r.hierarchy = solve_hierarchy(*r.model, {r.samples.points.position, r.samples.points.normal, r.samples.target_mm,
                                             r.samples.interior, nullptr},
                                  setup.levels, visibility, o.hierarchy(), progress);
    const double total = seconds_since(t0);
    r.timings_s.emplace_back("visibility", visibility_seconds);
    r.timings_s.emplace_back("optimisation", total - visibility_seconds);
  }
  r.guns = r.hierarchy.guns;
  r.on_strip = setup.levels.back().on_strip;
  finish_plan(r, *setup.backend, progress);
  return std::move(r);
}

PlanResult evaluate(Mesh mesh, GunState guns, std::vector<std::uint8_t> on_strip, const PlanOptions& o,
                    const ProgressFn& progress) {
  PlanResult r = start(std::move(mesh), o);
  auto backend = make_occlusion_backend(o.visibility, r.mesh);
  r.visibility_backend = backend->name();
  r.visibility_description = backend->description();
  {
    Timer timer{r, "sampling"};
    r.samples = make_point_set(r, o.sample_spacing_mm, kSampleStream, o.turk_iterations);
  }
  r.guns = std::move(guns);
  r.on_strip = std::move(on_strip);
  r.on_strip.resize(static_cast<size_t>(r.guns.size()), 0);
  r.level_sizes = {r.guns.size()};
  finish_plan(r, *backend, progress);
  return r;
}

}  // namespace sprayplan
