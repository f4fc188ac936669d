#include "sprayplan/planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <sstream>

#include "sprayplan/budget.h"
#include "sprayplan/creases.h"
#include "sprayplan/error.h"
#include "sprayplan/keep_out.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/random.h"
#include "sprayplan/reach.h"
#include "sprayplan/resident_memory.h"
#include "sprayplan/stopwatch.h"
#include "sprayplan/subdivision.h"
#include "sprayplan/surface_query.h"
#include "sprayplan/visibility_egl.h"

namespace sprayplan {

namespace {

// Streams of the one user seed: each point set draws from its own.
constexpr std::uint64_t kSampleStream = 1, kDenseStream = 2, kJudgeStream = 3;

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
  ~Timer() { r.add_timing(name, seconds_since(t0)); }
};

/// The points renumbered in a SampleIndex's leaf order: every cone query over them then comes
/// out ascending as found, with no sort (visibility.h). samples.csv and dense.csv list them so.
SurfacePoints in_leaf_order(const SurfacePoints& p) {
  const SampleIndex index(p.position, p.normal);
  const std::vector<Index>& order = index.leaf_order();
  const Index n = p.size();
  SurfacePoints q;
  q.position.resize(n, 3);
  q.normal.resize(n, 3);
  q.barycentric.resize(p.barycentric.rows() == n ? n : 0, 3);
  q.face.resize(p.face.size() == static_cast<size_t>(n) ? static_cast<size_t>(n) : 0);
  for (Index k = 0; k < n; ++k) {
    const Index i = order[static_cast<size_t>(k)];
    q.position.row(k) = p.position.row(i);
    q.normal.row(k) = p.normal.row(i);
    if (q.barycentric.rows() == n) q.barycentric.row(k) = p.barycentric.row(i);
    if (!q.face.empty()) q.face[static_cast<size_t>(k)] = p.face[static_cast<size_t>(i)];
  }
  return q;
}

EvaluatedPoints make_point_set(const PlanResult& r, double spacing, std::uint64_t stream, int iterations) {
  EvaluatedPoints e;
  TurkOptions t;
  t.spacing_mm = spacing;
  t.seed = derive_seed(r.options.seed, stream);
  t.iterations = iterations;
  e.points = in_leaf_order(distribute_points(r.mesh, r.topology, t));
  e.target_mm = targets_at(r.mesh, e.points, r.options.target_mm);
  e.masked = masked_points(r.mesh, e.points);
  for (Index i = 0; i < e.points.size(); ++i)
    if (e.masked[static_cast<size_t>(i)]) e.target_mm[i] = 0;  // bare: the objective weighs its deposit
  const double radius = r.options.footprint_radius_mm();
  e.boundary_distance_mm = boundary_distance(r.mesh, r.topology, e.points.position, radius);
  e.interior = interior_mask(e.boundary_distance_mm, radius);
  return e;
}

/// Thickness and reach at points under the final guns: the pairs from each gun's whole interval
/// with occlusion from its final position (the pairs that decide reachability; the thickness is
/// the same as from the final cones alone, since f tests the cone and the facing at the current
/// distance).
struct PointCover {
  Eigen::VectorXd thickness_mm;
  std::vector<std::uint8_t> reachable;
  std::int64_t pairs = 0;
  std::int64_t far_pairs = 0;  // of guns farther than PlanOptions::far_pair_mm()
  double far_share_of_deposit = 0;
};

PointCover cover_points(const PlanResult& r, const Points& pos, const Points& nrm, OcclusionBackend& backend,
                        const VisibilityOptions& vis) {
  const Index m = static_cast<Index>(pos.rows());
  PointCover c;
  c.thickness_mm = Eigen::VectorXd::Zero(m);
  c.reachable.assign(static_cast<size_t>(m), 0);
  if (m == 0) return c;
  const PlanOptions& o = r.options;
  const double d_mid = 0.5 * (o.distance_min_mm + o.distance_max_mm);
  const double min_influence = o.min_reach_pct / 100 * nominal_influence(*r.model, d_mid);
  // A compact patch of points at a time, so that only its pairs are held: a point's thickness
  // and reach depend on its own pairs alone, and those do not depend on the patch. The patches
  // are subtrees of one SampleIndex over all points (halved as SampleIndex::build halves), so
  // each patch's own index has its leaves and its queries need no sort. The first patch has
  // about kProbe points; the pairs per point seen so far size the rest to about kChunkPairs,
  // and a patch has at most eight times the points of the largest before it (a first patch on
  // surface that no gun reaches says little about the rest).
  constexpr std::int64_t kChunkPairs = std::int64_t{1} << 24;
  constexpr Index kProbe = 4096, kLeaf = 8;
  const std::vector<Index> order = SampleIndex(pos, nrm).leaf_order();
  double per_point = 0, far_sum = 0, total_sum = 0;
  Index done = 0, largest = 0;
  std::vector<std::pair<Index, Index>> todo{{0, m}};
  while (!todo.empty()) {
    const auto [a, b] = todo.back();
    todo.pop_back();
    const Index len = b - a;
    const bool large =
        done == 0 ? len > kProbe : per_point * static_cast<double>(len) > kChunkPairs || len > 8 * largest;
    if (len > kLeaf && large) {
      todo.emplace_back(a + len / 2, b);
      todo.emplace_back(a, a + len / 2);
      continue;
    }
    Points cp(len, 3), cn(len, 3);
    for (Index k = 0; k < len; ++k) {
      cp.row(k) = pos.row(order[static_cast<size_t>(a) + static_cast<size_t>(k)]);
      cn.row(k) = nrm.row(order[static_cast<size_t>(a) + static_cast<size_t>(k)]);
    }
    const SampleIndex index(cp, cn);
    const PairSet pairs = compute_visibility(index, r.guns.base, r.guns.direction, r.guns.distance_mm, vis, backend,
                                             nullptr, r.guns.interval);
    const PairsBySample by_sample = transpose(pairs, len);
    FarDeposit far;
    far.beyond_mm = o.far_pair_mm();
    const Eigen::VectorXd thickness = simulate_thickness(*r.model, cp, cn, r.guns, by_sample, &far);
    c.far_pairs += far.pairs;
    far_sum += far.thickness_mm.sum();
    total_sum += thickness.sum();
    const std::vector<std::uint8_t> reach =
        reachable_samples(*r.model, cp, cn, r.guns.base, r.guns.direction, r.guns.interval.lo_mm, r.guns.interval.hi_mm,
                          o.distance_min_mm, o.distance_max_mm, by_sample, min_influence, &r.guns.distance_mm);
    for (Index k = 0; k < len; ++k) {
      const Index i = order[static_cast<size_t>(a) + static_cast<size_t>(k)];
      c.thickness_mm[i] = thickness[k];
      c.reachable[static_cast<size_t>(i)] = reach[static_cast<size_t>(k)];
    }
    c.pairs += static_cast<std::int64_t>(by_sample.gun.size());
    done += len;
    largest = std::max(largest, len);
    per_point = std::max(1.0, static_cast<double>(c.pairs)) / static_cast<double>(done);
  }
  c.far_share_of_deposit = total_sum > 0 ? far_sum / total_sum : 0;
  return c;
}

/// Coating, errors and statistics of a point set under the final guns, with the visibility at
/// the guns' final distances.
void evaluate_points(PlanResult& r, EvaluatedPoints& e, OcclusionBackend& backend, const VisibilityOptions& vis) {
  PointCover c = cover_points(r, e.points.position, e.points.normal, backend, vis);
  e.pairs = c.pairs;
  e.far_pairs = c.far_pairs;
  e.far_share_of_deposit = c.far_share_of_deposit;
  e.thickness_mm = std::move(c.thickness_mm);
  e.reachable = std::move(c.reachable);
  e.rel_error = relative_errors(e.thickness_mm, e.target_mm);
  const Index m = e.points.size();
  // Masked surface is judged by its deposit alone (MaskDeposit): it needs no gun.
  std::vector<std::uint8_t> coated = e.reachable;
  for (Index i = 0; i < m; ++i) coated[i] = e.reachable[i] && !e.masked[i];
  e.unreachable = 0;
  for (Index i = 0; i < m; ++i) e.unreachable += !e.reachable[i] && !e.masked[i];
  std::vector<std::uint8_t> inner(static_cast<size_t>(m));
  for (Index i = 0; i < m; ++i) inner[i] = e.interior[i] && coated[i];
  e.all = error_stats(e.rel_error, coated);
  const double area_per_point = m > 0 ? r.surface_area_mm2 / m : 0.0;
  e.band = tolerance_band(e.thickness_mm, e.target_mm, coated, r.options.tolerance_pct, area_per_point);
  e.mask = mask_deposit(e.thickness_mm, e.masked, r.options.mask.tolerance_um, area_per_point);
  e.inner = error_stats(e.rel_error, inner);
  const double radius = r.options.footprint_radius_mm();
  const Eigen::VectorXd to_crease = edge_distance(r.mesh, r.creases, e.points.position, radius);
  std::vector<std::uint8_t> away(static_cast<size_t>(m));
  for (Index i = 0; i < m; ++i) away[i] = coated[i] && to_crease[i] > radius;
  e.away_from_creases = error_stats(e.rel_error, away);
  if (r.mesh.has_mask()) {
    const double band = r.options.mask_band_mm();
    const Eigen::VectorXd to_rim = edge_distance(r.mesh, mask_rim_edges(r.mesh, r.topology), e.points.position, band);
    for (Index i = 0; i < m; ++i) away[i] = coated[i] && to_rim[i] > band;
    e.beyond_mask_band = error_stats(e.rel_error, away);
  }
}

std::string percent(double fraction) {
  std::ostringstream s;
  s.precision(3);
  s << 100 * fraction << " %";
  return s.str();
}

/// One line each, with the figure, where the cover is poor (stderr and report.json).
void add_quality_warnings(PlanResult& r) {
  const PlanOptions& o = r.options;
  auto unreachable = [&](const EvaluatedPoints& e, const char* set) {
    if (e.unreachable_share() > 0.01)
      r.warnings.push_back(
          percent(e.unreachable_share()) + " of the surface (" + std::to_string(e.unreachable) + " " + set +
          ", about " + std::to_string(static_cast<long>(e.unreachable_share() * r.surface_area_mm2)) +
          " mm²) is unreachable: no admissible gun " +
          (o.min_reach_pct > 0 ? "coats it at " + percent(o.min_reach_pct / 100) + " of its nominal rate"
                               : std::string("sprays it")) +
          " (samples.csv column 'reachable')");
  };
  unreachable(r.samples, "samples");
  if (r.dense.points.size() > 0 && r.samples.unreachable_share() <= 0.01) unreachable(r.dense, "dense points");
  if (r.samples.inner.count > 0 && 100 * r.samples.inner.max_abs_rel_error > o.warn_above_pct)
    r.warnings.push_back("interior maximum error " + percent(r.samples.inner.max_abs_rel_error) +
                         " exceeds --warn-above " + percent(o.warn_above_pct / 100) + " (interior mean " +
                         percent(r.samples.inner.mean_abs_rel_error) + ")");
  if (!r.admissibility.empty() && r.admissibility.back().dropped > 0) {
    const AdmissibilitySummary& a = r.admissibility.back();
    if (r.guns_input_given)
      r.warnings.push_back(std::to_string(a.dropped) + " of " + std::to_string(a.guns) +
                           " given guns stand inside the part, behind a wall or within the clearance " +
                           std::to_string(o.clearance_mm) + " mm of it");
    else
      r.warnings.push_back(
          std::to_string(a.dropped) + " of " + std::to_string(a.guns) +
          " guns of the finest level dropped: no distance in [d_min, d_max] is free of the part with " +
          "the clearance " + std::to_string(o.clearance_mm) + " mm (" + std::to_string(a.shortened) +
          " more kept with a shorter interval)");
  }
  if (r.recompute.max_abs_diff_over_target > 1e-3)
    r.warnings.push_back("recomputation mismatch: at sample " + std::to_string(r.recompute.worst_point) +
                         " an independent recomputation differs by " + percent(r.recompute.max_abs_diff_over_target) +
                         " of target (checked " + std::to_string(r.recompute.points) + " samples)");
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
    // The map users look at: the workpiece's edges split to about the dense set's spacing, every
    // vertex evaluated like a sample, with the same reach rule. The workpiece's own vertices
    // come first, so their values are those of coating.ply as it was before the split.
    SubdivisionOptions so;
    so.max_edge_mm = o.sample_spacing_mm / (o.dense_factor > 0 ? o.dense_factor : 2.0);
    // A million faces keeps the map and its pictures to tens of MB, whatever the part.
    so.max_faces = std::max<Index>(1000000, r.mesh.num_faces());
    Subdivision sub = subdivide_long_edges(r.mesh, so);
    CoatingMap& c = r.coating_map;
    c.mesh = std::move(sub.mesh);
    c.face_parent = std::move(sub.face_parent);
    c.max_edge_mm = so.max_edge_mm;
    c.complete = sub.complete;
    const Points nrm = vertex_normals(c.mesh);
    PointCover cover = cover_points(r, c.mesh.vertices, nrm, backend, vis);
    c.thickness_mm = std::move(cover.thickness_mm);
    c.target_mm =
        c.mesh.has_target() ? c.mesh.vertex_target_mm : Eigen::VectorXd::Constant(c.mesh.num_vertices(), o.target_mm);
    const Index nv = c.mesh.num_vertices();
    c.masked.assign(static_cast<size_t>(nv), 0);
    if (c.mesh.has_mask())
      for (Index v = 0; v < nv; ++v)
        if (c.mesh.vertex_mask[v] >= 0.5) c.masked[static_cast<size_t>(v)] = 1, c.target_mm[v] = 0;
    c.rel_error = relative_errors(c.thickness_mm, c.target_mm);
    c.reachable = std::move(cover.reachable);
    const Index v0 = r.mesh.num_vertices();
    r.vertex_thickness_mm = c.thickness_mm.head(v0);
    r.vertex_target_mm = r.mesh.has_target() ? r.mesh.vertex_target_mm : Eigen::VectorXd::Constant(v0, o.target_mm);
    r.vertex_rel_error = relative_errors(r.vertex_thickness_mm, r.vertex_target_mm);
  }
  {
    Timer timer{r, "recomputation check"};
    const SurfaceQuery query(r.mesh);
    r.recompute = recompute_check(query, *r.model, r.guns, r.samples.points.position, r.samples.points.normal,
                                  r.samples.target_mm, r.samples.thickness_mm);
  }
  add_quality_warnings(r);
  r.total_spray_time_s = r.guns.time_s.sum();
  const EvaluatedPoints& best = r.dense.points.size() > 0 ? r.dense : r.samples;
  r.deposited_volume_mm3 =
      best.points.size() > 0 ? best.thickness_mm.sum() * r.surface_area_mm2 / best.points.size() : 0;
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
  if (o.orient) r.orientation = orient_outward(r.mesh);
  if (o.flip) flip_orientation(r.mesh);
  r.topology = build_topology(r.mesh);
  r.creases = crease_edges(r.mesh, r.topology, o.crease_angle_deg);
  r.surface_area_mm2 = surface_area(r.mesh);
  if (!o.mask.mesh_path.empty()) {
    MeshLoadOptions lo;
    lo.unit_scale = o.unit_scale;
    mask_from_mesh(r.mesh, load_mesh(o.mask.mesh_path, lo), o.mask.mesh_distance_mm);
  }
  // Gauss–Newton's truncated conjugate gradients do not resolve a mask's weights (a masked
  // sample weighs (3 S/τ)², about 2e4 times another): on the door skin the dense maximum beyond
  // the ramp band stayed at 4–5 % against L-BFGS-B's 1.1 % (docs/solvers.md). A plan with a mask
  // is solved by L-BFGS-B; report.json's parameters say which solver ran.
  if (r.mesh.has_mask() && o.solver == SolverKind::kGaussNewton) r.options.solver = SolverKind::kLbfgsb;
  r.warnings = check_budget(r.mesh, r.topology, o).warnings;  // refuses what cannot work, before it is allocated
  r.model = std::make_shared<const DepositionModel>(o.deposition);
  return r;
}

}  // namespace

void PlanResult::add_timing(const std::string& phase, double seconds, bool at_its_end) {
  timings_s.emplace_back(phase, seconds);
  if (at_its_end) peak_resident_mib.emplace_back(phase, sprayplan::peak_resident_mib());
}

bool DistributionOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (workers < 0 || workers > 1024)
    why << "workers must lie in [0, 1024] (0: none), got " << workers;
  else if (patches < 0 || patches > 4096)
    why << "patches must lie in [0, 4096] (0: one per worker), got " << patches;
  else if (overlap < 1 || overlap > 4)
    why << "overlap must lie in [1, 4] hops, got " << overlap;
  else if (global_iterations < 0)
    why << "global_iterations must be >= 0, got " << global_iterations;
  else if (global_wls_rounds < 0 || global_wls_rounds > 20)
    why << "global_wls_rounds must lie in [0, 20], got " << global_wls_rounds;
  else if (reconcile != "all" && reconcile != "seam")
    why << "reconcile must be all or seam, got '" << reconcile << "'";
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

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
      !positive(gun_spacing_mm, "gun_spacing_mm") || !positive(distance_min_mm, "distance_min_mm") ||
      !positive(unit_scale, "unit_scale")) {
    // positive() has said why.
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
  } else if (cg_max_iterations < 1) {
    why << "cg_max_iterations must be >= 1, got " << cg_max_iterations;
  } else if (!(cg_tolerance > 0 && cg_tolerance < 1)) {
    why << "cg_tolerance must lie in (0, 1), got " << cg_tolerance;
  } else if (wls_solver && *wls_solver == SolverKind::kNone) {
    why << "wls_solver must be lbfgsb, gauss-newton or descent, not none";
  } else if (wls_max_iterations < 0) {
    why << "wls_max_iterations must be >= 0, got " << wls_max_iterations;
  } else if (coarse_polish_iterations < 0) {
    why << "coarse_polish_iterations must be >= 0, got " << coarse_polish_iterations;
  } else if (!(relative_decrease < 1) || !std::isfinite(relative_decrease)) {
    why << "relative_decrease must be < 1 (negative: the solver's default), got " << relative_decrease;
  } else if (visibility != "embree" && visibility != "egl" && visibility != "brute-force") {
    why << "visibility must be embree or egl, got '" << visibility << "'";
  } else if (!(clearance_mm >= 0) || !std::isfinite(clearance_mm) || clearance_mm >= distance_min_mm) {
    why << "clearance_mm must lie in [0, distance_min_mm = " << distance_min_mm << ") mm, got " << clearance_mm;
  } else if (!(max_tilt_deg >= 0 && max_tilt_deg <= 80)) {
    why << "max_tilt_deg must lie in [0, 80] degrees, got " << max_tilt_deg;
  } else if (!(warn_above_pct >= 0) || !std::isfinite(warn_above_pct)) {
    why << "warn_above_pct must be a finite percentage >= 0, got " << warn_above_pct;
  } else if (!(min_reach_pct >= 0 && min_reach_pct < 100)) {
    why << "min_reach_pct must lie in [0, 100) percent, got " << min_reach_pct;
  } else if (!(neighbour_angle_deg > 0 && neighbour_angle_deg <= 180)) {
    why << "neighbour_angle_deg must lie in (0, 180] degrees (180: any direction), got " << neighbour_angle_deg;
  } else if (!process.validate(&inner)) {
    why << "process." << inner;
  } else if (!mask.validate(&inner)) {
    why << "mask." << inner;
  } else if (!(tolerance_pct > 0 && tolerance_pct < 100)) {
    why << "tolerance_pct must lie in (0, 100) percent, got " << tolerance_pct;
  } else if (!(density_g_per_cm3 >= 0 && density_g_per_cm3 < 100)) {
    why << "density_g_per_cm3 must lie in [0, 100) g/cm³ (0: no grams), got " << density_g_per_cm3;
  } else if (!(crease_angle_deg > 0 && crease_angle_deg <= 180)) {
    why << "crease_angle_deg must lie in (0, 180] degrees (180: no creases), got " << crease_angle_deg;
  } else if (!std::isfinite(extend_boundary_mm) || extend_boundary_mm > 10 * footprint_radius_mm()) {
    // Strip guns look along the boundary face's normal: beyond d_max·tan γ (≈ 1.3 R) from the
    // edge their cone misses the part, so a wider strip only adds guns that spray nothing.
    why << "extend_boundary_mm must be finite and at most 10 R = " << 10 * footprint_radius_mm()
        << " mm (strip guns farther out cannot reach the part), got " << extend_boundary_mm;
  } else if (turk_iterations < 0 || turk_iterations > 10000) {
    why << "turk_iterations must lie in [0, 10000], got " << turk_iterations;
  } else if (!(dense_factor == 0 || (dense_factor >= 1 && dense_factor <= 8))) {
    why << "dense_factor must be 0 (off) or lie in [1, 8], got " << dense_factor;
  } else if (!(wls_judge_factor == 0 || (wls_judge_factor >= 0.5 && wls_judge_factor <= 4))) {
    why << "wls_judge_factor must be 0 (judge at the samples) or lie in [0.5, 4], got " << wls_judge_factor;
  } else if (units != "mm" && units != "cm" && units != "m" && units != "in") {
    why << "units must be mm, cm, m or in, got '" << units << "'";
  } else if (!distribution.validate(&inner)) {
    why << "distribution." << inner;
  }
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

double default_relative_decrease(SolverKind kind) {
  // SPEC §4 fixes 1e-7 for the paper's descent. L-BFGS-B reaches within 1 % of its converged
  // objective long before that (measured in docs/solvers.md), so it stops at 1e-5.
  // Gauss–Newton's test is per iteration (each is worth many gradient steps): 1e-4 there.
  if (kind == SolverKind::kGaussNewton) return 1e-4;
  return kind == SolverKind::kLbfgsb ? 1e-5 : 1e-7;
}

int default_max_iterations(SolverKind kind) {
  // SPEC §4: 500 for the descent. L-BFGS-B on the B-pillar's finest level is within 0.6 % of its
  // 500-iteration objective after 200 (docs/solvers.md).
  // Gauss–Newton on the B-pillar's finest level: 20 iterations reach the objective of 200 of
  // L-BFGS-B's (docs/solvers.md).
  if (kind == SolverKind::kGaussNewton) return 20;
  return kind == SolverKind::kLbfgsb ? 200 : 500;
}

double PlanOptions::footprint_radius_mm() const {
  return 0.5 * (distance_min_mm + distance_max_mm) * std::tan(deposition.opening_angle_deg * std::numbers::pi / 180);
}

double PlanOptions::far_pair_mm() const { return 2 * distance_max_mm; }

double PlanOptions::mask_band_mm() const {
  return 2 * distance_max_mm * std::tan(deposition.opening_angle_deg * std::numbers::pi / 180);
}

HierarchyOptions PlanOptions::hierarchy() const {
  HierarchyOptions h;
  h.distance_min_mm = distance_min_mm;
  h.distance_max_mm = distance_max_mm;
  h.objective.cd = cd;
  h.objective.ct = ct;
  h.objective.neighbour_max_angle_deg = neighbour_angle_deg;
  h.reach_min_fraction = min_reach_pct / 100;
  h.objective.mask_tolerance_mm = 1e-3 * mask.tolerance_um;
  h.solver.kind = solver;
  h.solver.max_iterations = max_iterations >= 0 ? max_iterations : default_max_iterations(solver);
  h.solver.relative_decrease = relative_decrease >= 0 ? relative_decrease : default_relative_decrease(solver);
  h.wls_max_iterations = wls_max_iterations;
  h.coarse_polish_iterations = solver == SolverKind::kGaussNewton ? coarse_polish_iterations : 0;
  h.solver.cg_max_iterations = cg_max_iterations;
  h.solver.cg_tolerance = cg_tolerance;
  // A coarse level starts the next one: 5 Gauss–Newton steps there, then the polish, gave the
  // final figures that solving it out gave (docs/solvers.md). The other solvers keep their whole
  // limit there, as before.
  h.coarse_max_iterations = coarse_max_iterations >= 0           ? coarse_max_iterations
                            : solver == SolverKind::kGaussNewton ? 5
                                                                 : h.solver.max_iterations;
  const SolverKind rounds = wls_solver_kind();
  h.wls_solver = rounds;
  h.wls_relative_decrease = default_relative_decrease(rounds);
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

namespace {

AdmissibilityOptions admissibility_options(const PlanOptions& o, const KeepOut* keep_out) {
  AdmissibilityOptions a;
  a.keep_out = keep_out;
  a.distance_min_mm = o.distance_min_mm;
  a.distance_max_mm = o.distance_max_mm;
  a.clearance_mm = o.clearance_mm;
  a.max_tilt_deg = o.max_tilt_deg;
  return a;
}

void restrict_to_admissible(std::vector<GunLevel>& levels, const Mesh& mesh, const PlanOptions& o,
                            std::vector<AdmissibilitySummary>& summaries) {
  const SurfaceQuery query(mesh);
  const KeepOut keep_out = o.keep_out.empty() ? KeepOut() : KeepOut::load(o.keep_out, o.unit_scale);
  const AdmissibilityOptions a = admissibility_options(o, &keep_out);
  summaries.clear();
  for (GunLevel& level : levels) {
    if (level.size() == 0) continue;
    AdmissibilitySummary sum;
    level.interval = admissible_intervals(query, level.base, level.direction, a, &sum, &level.on_strip);
    sum.reaimed = reaim_blocked_guns(query, level.base, level.direction, level.interval, a, &level.on_strip);
    sum.dropped -= sum.reaimed;
    level = level.select(admissible_guns(level.interval));
    summaries.push_back(sum);
  }
}

}  // namespace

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
    const bool split = o.crease_directions || (o.crease_strips && r.strip_width_mm > 0);
    surface =
        build_gun_surface(r.mesh, r.topology, r.strip_width_mm, 5, split ? o.crease_angle_deg : 180, o.crease_strips);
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
    if (o.crease_guns)
      for (GunLevel& level : setup.levels)
        if (level.size() > 0) add_crease_guns(r.mesh, r.topology, o.crease_angle_deg, level);
    for (GunLevel& level : setup.levels) {
      const Index placed = level.size();
      level = level.select(guns_off_mask(r.mesh, level));
      r.guns_on_mask = placed - level.size();  // the finest level's, the last
    }
  }
  notice(progress, "admissible guns");
  {
    Timer timer{r, "admissibility"};
    restrict_to_admissible(setup.levels, r.mesh, o, r.admissibility);
    // A coarse level that lost every gun has nothing to hand on: the hierarchy starts below it.
    if (o.solver != SolverKind::kNone && setup.levels.size() > 1) {
      std::vector<GunLevel> kept;
      for (size_t l = 0; l < setup.levels.size(); ++l)
        if (setup.levels[l].size() > 0 || l + 1 == setup.levels.size()) kept.push_back(std::move(setup.levels[l]));
      setup.levels = std::move(kept);
    }
    for (const GunLevel& l : setup.levels)
      if (l.size() > 0) r.level_sizes.push_back(l.size());
  }
  if (!setup.levels.empty() && setup.levels.back().size() == 0)
    throw input_error("no gun can stand anywhere over this workpiece: every gun position within [" +
                      std::to_string(o.distance_min_mm) + ", " + std::to_string(o.distance_max_mm) +
                      "] mm is inside the part or closer than the clearance " + std::to_string(o.clearance_mm) +
                      " mm to it (check the orientation, --flip, --clearance)");
  return setup;
}

PlanResult plan(Mesh mesh, const PlanOptions& o, const ProgressFn& progress) {
  PlanSetup setup = prepare_plan(std::move(mesh), o, progress);
  PlanResult& r = setup.result;
  // What the objective sees: the samples and, with a mask, a row of masked samples on its rim
  // (masks.h, mask_rim_points). The Turk set's masked samples nearest the rim stand up to a
  // spacing inside it, so the solver could let the coated side's ramp run on into the mask
  // between them; the row holds the deposit at the rim itself, where it is largest. Only the
  // solve sees the row: `samples` stays the even set its area statistics assume, and the dense
  // set judges the result.
  Points position = r.samples.points.position, normal = r.samples.points.normal;
  Eigen::VectorXd target = r.samples.target_mm;
  std::vector<std::uint8_t> interior = r.samples.interior;
  Eigen::VectorXd importance = Eigen::VectorXd::Ones(position.rows());
  if (o.mask.rim_spacing > 0 && o.solver != SolverKind::kNone) {
    const SurfacePoints rim = mask_rim_points(r.mesh, o.mask.rim_spacing * o.sample_spacing_mm);
    const Index m = position.rows(), k = rim.size();
    r.mask_rim_samples = k;
    position.conservativeResize(m + k, 3), normal.conservativeResize(m + k, 3), target.conservativeResize(m + k);
    position.bottomRows(k) = rim.position, normal.bottomRows(k) = rim.normal, target.tail(k).setZero();
    const double radius = o.footprint_radius_mm();
    const std::vector<std::uint8_t> inner =
        interior_mask(boundary_distance(r.mesh, r.topology, rim.position, radius), radius);
    interior.insert(interior.end(), inner.begin(), inner.end());
    // A Turk sample stands for a spacing² of surface, a rim point for rim_spacing of that along
    // the rim: weighed by its share, the row counts like one row of masked samples, only seen
    // finer. At full weight it outweighed the coated side near the rim and stiffened the solve
    // (door skin, 2 levels, dense set: the error beyond the ramp band rose from 0.35 to 9.0 %).
    importance.conservativeResize(m + k);
    importance.tail(k).setConstant(o.mask.rim_spacing);
  }
  if (r.mesh.has_mask()) {
    // The weighted rounds are kept while the interior maximum error improves. Within the ramp
    // band of a mask that maximum is the ramp itself (the coating must fall to the mask's
    // tolerance there: physics, not the solver's to fix), so the rounds are judged beyond it.
    // Judged on the ramp, a round that leaned on the ramp's samples was kept at the cost of the
    // rest (door skin, dense set beyond the band: 0.24 % mean error against 0.14 % judged here).
    const double band = o.mask_band_mm();
    const Eigen::VectorXd to_rim =
        edge_distance(r.mesh, mask_rim_edges(r.mesh, r.topology), r.samples.points.position, band);
    for (Index i = 0; i < r.samples.points.size(); ++i)
      if (!r.samples.masked[static_cast<size_t>(i)] && to_rim[i] <= band) interior[static_cast<size_t>(i)] = 0;
  }
  const SampleData solved{position, normal, target, interior, nullptr, &importance};
  const SampleIndex index(solved.position, solved.normal);
  const VisibilityOptions vis = visibility_options(o, o.distance_min_mm, o.distance_max_mm);
  double visibility_seconds = 0;
  const VisibilityFn visibility = [&](const GunLevel& level, const Eigen::VectorXd& d, VisibilitySummary* summary) {
    const auto t0 = Clock::now();
    PairSet p = compute_visibility(index, level.base, level.direction, d, vis, *setup.backend, summary, level.interval);
    visibility_seconds += seconds_since(t0);
    return p;
  };
  // The weighted rounds' judge: a point set of its own seed stream, so that the dense set stays
  // an independent check of what the rounds chose.
  std::optional<EvaluatedPoints> judge_points;
  std::optional<SampleIndex> judge_index;
  std::optional<JudgeSet> judge;
  if (o.wls_judge_factor > 0 && o.wls_rounds > 0 && o.solver != SolverKind::kNone && !r.mesh.has_mask()) {
    Timer timer{r, "judge set"};
    judge_points = make_point_set(r, o.sample_spacing_mm / o.wls_judge_factor, kJudgeStream, 2);
    judge_index.emplace(judge_points->points.position, judge_points->points.normal);
    judge.emplace(JudgeSet{judge_points->points.position, judge_points->points.normal, judge_points->target_mm,
                           judge_points->interior,
                           [&](const GunLevel& level, const Eigen::VectorXd& d, VisibilitySummary* summary) {
                             const auto t0 = Clock::now();
                             PairSet p = compute_visibility(*judge_index, level.base, level.direction, d, vis,
                                                            *setup.backend, summary, level.interval);
                             visibility_seconds += seconds_since(t0);
                             return p;
                           }});
  }
  {
    const auto t0 = Clock::now();
    notice(progress, "optimisation");
    r.hierarchy = solve_hierarchy(*r.model, solved, setup.levels, visibility, r.options.hierarchy(), progress, nullptr,
                                  judge ? &*judge : nullptr);
    const double total = seconds_since(t0);
    r.add_timing("visibility", visibility_seconds);
    r.add_timing("optimisation", total - visibility_seconds);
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
  {
    Timer timer{r, "admissibility"};
    // A given gun set is simulated as it stands; where it stands is checked all the same.
    const SurfaceQuery query(r.mesh);
    const KeepOut keep_out = o.keep_out.empty() ? KeepOut() : KeepOut::load(o.keep_out, o.unit_scale);
    AdmissibilitySummary sum;
    const DistanceIntervals own = admissible_intervals(query, r.guns.base, r.guns.direction,
                                                       admissibility_options(o, &keep_out), &sum, &r.on_strip);
    Index outside = 0;
    for (Index j = 0; j < r.guns.size(); ++j) {
      const double d = r.guns.distance_mm[j];
      if (!(own.lo_mm[j] <= d && d <= own.hi_mm[j])) ++outside;
    }
    sum.dropped = outside;  // here: guns that stand where no gun may
    r.admissibility = {sum};
    r.guns_input_given = true;
    if (r.guns.interval.size() != r.guns.size()) {
      // Without intervals in the file, reachability is judged over [d_min, d_max] and the
      // distance each gun actually has.
      r.guns.interval.lo_mm = r.guns.distance_mm.cwiseMin(o.distance_min_mm);
      r.guns.interval.hi_mm = r.guns.distance_mm.cwiseMax(o.distance_max_mm);
    }
  }
  finish_plan(r, *backend, progress);
  return r;
}

}  // namespace sprayplan
