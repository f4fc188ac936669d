#pragma once
// The whole job on one machine: samples, gun levels, visibility, the solve, the final
// statistics (SPEC §4–§6). `sprayplan plan` and `sprayplan evaluate` call these; the
// distributed coordinator reuses the same steps per patch.

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "sprayplan/coating.h"
#include "sprayplan/deposition.h"
#include "sprayplan/guns.h"
#include "sprayplan/hierarchy.h"
#include "sprayplan/masks.h"
#include "sprayplan/mesh.h"
#include "sprayplan/orientation.h"
#include "sprayplan/process.h"
#include "sprayplan/quality.h"
#include "sprayplan/recompute.h"
#include "sprayplan/sampling.h"
#include "sprayplan/solver.h"
#include "sprayplan/statistics.h"
#include "sprayplan/visibility.h"

namespace sprayplan {

/// How a job is cut into patches and put back together (docs/distribution.md): `plan --workers
/// --patches`, `sprayplan coordinator` and the service. A local run has neither workers nor
/// patches.
struct DistributionOptions {
  int workers = 0;  // `plan`: in-process workers (0: a local run unless patches > 1)
  int patches = 0;  // 0: one per worker
  /// Overlap in visibility hops: 1 = the guns that see the patch's samples and the samples its
  /// guns see; each further hop adds the next ring. At 8 patches on the B-pillar three hops kept
  /// the maximum error along the patch borders within 10 % of the single-patch run's, two hops
  /// 27 % (docs/distribution.md).
  int overlap = 3;
  /// The final descent over all guns (P > 1), and per weighted round. With a three-hop overlap
  /// the stitched cover is already within 3 % of where 100 iterations end (docs/distribution.md).
  int global_iterations = 20;
  int global_wls_rounds = 0;  // weighted rounds after it, while the interior maximum improves
  /// What the final descent frees: "all" the guns, or the "seam" band's (two rings of guns around
  /// the samples coated by two patches) with the rest fixed. On the B-pillar the seam band took
  /// half the descent's time but left the dense mean 1.3 % higher at 4 patches: every gun's
  /// further iterations also polish each patch's inside (docs/distribution.md).
  std::string reconcile = "all";

  /// Whether `plan` cuts the job at all.
  bool distributed() const { return workers > 0 || patches > 1; }
  int patch_count() const { return patches > 0 ? patches : workers > 0 ? workers : 1; }
  bool validate(std::string* error) const;
};

struct PlanOptions {
  double target_mm = 1.0;          // used where the mesh has no per-vertex target_mm
  double sample_spacing_mm = 4.2;  // SPEC §1 defaults: the paper's B-pillar densities
  double gun_spacing_mm = 4.7;     // finest level
  int levels = 3;                  // coarsest spacing 4.7·2 = 9.4 mm ≤ R
  double distance_min_mm = 32.5;
  double distance_max_mm = 65;
  /// Free radius around every gun position (SPEC §2, admissible guns), mm.
  double clearance_mm = 15;
  /// A gun with no admissible distance along its smoothed direction is tilted by up to this
  /// (degrees) to find room (admissible.h); 0 drops it.
  double max_tilt_deg = 45;
  /// Edges whose faces turn by more than this are creases (sharp features): the statistics are
  /// also given without a band of R around them. 180: none.
  double crease_angle_deg = 40;
  /// Stop the direction smoothing at convex creases (guns near a CAD edge aim at their own
  /// face) even without crease_strips, which stop it anyway. Alone it measured worse than the
  /// paper's smoothing on closed CAD parts (docs/real-parts.md): a face's edge then gets only
  /// half a footprint, like a boundary without its strip. Concave creases are always smoothed
  /// across: the tilt keeps the guns clear of the other wall.
  bool crease_directions = false;
  /// Extra guns along convex creases, aimed along the bisector of the two faces' normals, one
  /// per gun spacing of each level (guns.h add_crease_guns).
  bool crease_guns = true;
  /// A virtual strip beyond every convex crease, on both faces' sides, as at a sheet's boundary
  /// (guns.h build_gun_surface): a CAD face's edge then gets whole footprints. Implies that the
  /// directions are not smoothed across convex creases. Needs the boundary strip (its width).
  bool crease_strips = true;
  /// A point is reachable when some admissible gun can coat it at this percentage of the rate a
  /// gun gives the surface straight below it at mid distance (reach.h); 0: any deposit.
  double min_reach_pct = 0;
  /// A warning when the interior maximum error (reachable samples) exceeds this, percent.
  double warn_above_pct = 10;
  DepositionOptions deposition;
  /// Feed, solids and transfer efficiency behind deposition.flow_rate_mm3_per_s when Q came
  /// from them (process.h); recorded in report.json.
  ProcessSettings process;
  /// The ± band around the target for the quality sheet figures (percent).
  double tolerance_pct = 10;
  /// Dried film density (g/cm³) for the material totals in grams; 0: volumes only.
  double density_g_per_cm3 = 0;
  /// Surface that must stay bare (masks.h).
  MaskOptions mask;
  /// Keep-out volumes where no gun may stand (keep_out.h): a JSON file of boxes or a closed
  /// mesh; empty: none.
  std::string keep_out;
  double cd = 5;
  double ct = 5;
  /// Smoothness neighbours only among guns whose directions differ by less than this (degrees),
  /// so Z_d and Z_t do not tie a face's guns to the other face's across a crease. 180: the
  /// paper's k nearest, whatever their direction.
  double neighbour_angle_deg = 40;
  /// L-BFGS-B by default. Gauss–Newton (docs/solvers.md) takes a third of its pair evaluations
  /// on the B-pillar at the same errors, but left fandisk's dense mean at 1.07 % against 1.00 %.
  SolverKind solver = SolverKind::kLbfgsb;
  /// Per solve; < 0: the solver's default (descent 500, lbfgsb 200, gauss-newton 20).
  int max_iterations = -1;
  /// The levels coarser than the finest; < 0: gauss-newton 5, the others max_iterations.
  int coarse_max_iterations = -1;
  /// Gauss–Newton: L-BFGS-B iterations after it on each coarse level (docs/solvers.md).
  int coarse_polish_iterations = 30;
  /// The weighted rounds' minimiser; empty: L-BFGS-B after gauss-newton, else `solver`.
  std::optional<SolverKind> wls_solver;
  /// Gauss–Newton's conjugate gradients per step, at most, and their relative residual.
  int cg_max_iterations = 20;
  double cg_tolerance = 0.1;
  /// Stop when Z fell by less than this, relative, over 10 iterations; < 0: the solver's
  /// default (descent 1e-7 as SPEC §4 says, L-BFGS-B 1e-5).
  double relative_decrease = -1;
  int wls_rounds = 5;
  /// Per weighted round (warm-started). 40 after Gauss–Newton levels gave the B-pillar the same
  /// errors with a fifth fewer evaluations in the rounds, but the ALSTOM part a dense mean of
  /// 1.36 % against 1.19 % (another round kept): 50 for every solver (docs/solvers.md).
  int wls_max_iterations = 50;
  /// The weighted rounds are judged on an independent point set of spacing
  /// sample_spacing_mm / wls_judge_factor: a round is kept while the interior maximum there
  /// improves. 0: judged at the samples, as the paper does (the solver then chases the samples'
  /// maximum while the error between them grows). A plan with a mask is judged at the samples.
  double wls_judge_factor = 1.5;
  std::string visibility = "embree";  // "embree" or "egl"
  double extend_boundary_mm = -1;     // strip width; < 0: the footprint radius R; 0: off
  std::uint64_t seed = 1;
  int turk_iterations = 40;
  /// The independent evaluation set has spacing sample_spacing_mm / dense_factor (about
  /// dense_factor² times the samples); 0 skips it.
  double dense_factor = 2.0;
  /// Closed solids coated on the outside and every component's winding made consistent
  /// (orientation.h) before anything else; false keeps the file's winding as it is.
  bool orient = true;
  /// Applied after the orientation: coats the other side of everything (the loader must not
  /// flip as well).
  bool flip = false;
  // Recorded in the report; applied when the mesh is loaded.
  double unit_scale = 1.0;   // file units -> mm, --units included (finalise multiplies them)
  std::string units = "mm";  // --units as given: mm, cm, m or in
  DistributionOptions distribution;

  bool validate(std::string* error) const;
  /// R = ((d_min + d_max)/2)·tan γ (SPEC §5).
  double footprint_radius_mm() const;
  /// 2·d_max·tan γ: the width of the band along a mask's rim where the coating ramps down.
  double mask_band_mm() const;
  /// 2·d_max: a pair whose gun stands farther than this from its point is a far one, beyond any
  /// footprint of a gun that looks at the point (report.json `far_pairs`, coating.h FarDeposit).
  double far_pair_mm() const;
  double strip_width_mm() const { return extend_boundary_mm < 0 ? footprint_radius_mm() : extend_boundary_mm; }
  HierarchyOptions hierarchy() const;
  SolverKind wls_solver_kind() const {
    return wls_solver ? *wls_solver : solver == SolverKind::kGaussNewton ? SolverKind::kLbfgsb : solver;
  }
};

/// A point set with the coating evaluated on it.
struct EvaluatedPoints {
  SurfacePoints points;
  Eigen::VectorXd target_mm, thickness_mm, rel_error, boundary_distance_mm;
  std::vector<std::uint8_t> interior;
  /// 1 where some gun, somewhere in its admissible interval, has the point in its cone, facing
  /// it, with the segment from the gun's final position clear (SPEC §2), and coats it there at
  /// least at options.min_reach_pct of the nominal rate (reach.h).
  std::vector<std::uint8_t> reachable;
  /// Over the reachable points (all, interior); the unreachable ones are counted apart and never
  /// averaged in.
  ErrorStats all, inner;
  /// Over the reachable points farther than R from every crease: faces judged apart from edges.
  ErrorStats away_from_creases;
  Index unreachable = 0;
  std::int64_t pairs = 0;
  /// Of those, the pairs whose gun stands farther than options.far_pair_mm() from the point,
  /// and their share of the deposit summed over the points (report.json `far_pairs`).
  std::int64_t far_pairs = 0;
  double far_share_of_deposit = 0;
  /// 1 on masked surface (target 0): apart from every error statistic and from reachability.
  std::vector<std::uint8_t> masked;
  ToleranceBand band;  // over the reachable unmasked points
  MaskDeposit mask;
  /// Over the reachable coated points farther from the mask's rim than a footprint's diameter
  /// at d_max, the band where the coating must ramp down to spare the mask.
  ErrorStats beyond_mask_band;

  double unreachable_share() const {
    return points.size() > 0 ? static_cast<double>(unreachable) / static_cast<double>(points.size()) : 0.0;
  }
};

/// The coating where a user looks (coating.ply, report.html): at the vertices of the workpiece
/// with its edges split down to about the dense set's spacing (subdivision.h), each vertex
/// evaluated like a sample (its own visibility and reach), with the vertex normal.
struct CoatingMap {
  Mesh mesh;                       // its first vertices are the workpiece's, in order
  std::vector<Index> face_parent;  // the workpiece face each face lies in
  double max_edge_mm = 0;          // the edge length asked for
  bool complete = true;            // false: the face budget stopped the splitting early
  Eigen::VectorXd thickness_mm, target_mm, rel_error;
  std::vector<std::uint8_t> reachable, masked;
};

/// What a caller that ran the job its own way adds to the outputs: the distributed coordinator's
/// figures (coordinator/include/sprayplan/dist/distribution_report.h). Empty for a local run.
struct OutputAdditions {
  /// report.json sections, by name, after "parameters" and "quality".
  std::vector<std::pair<std::string, nlohmann::ordered_json>> report_sections;
  /// samples.csv columns, one value per sample, after the others.
  std::vector<std::pair<std::string, std::vector<Index>>> sample_columns;
  /// report.html's objective plot: more stages after the levels and rounds.
  std::vector<std::pair<std::string, std::vector<double>>> convergence;
  /// report.html: a table, its rows plain text (escaped when written).
  struct Table {
    std::string title, note;
    std::vector<std::string> columns;
    std::vector<std::vector<std::string>> rows;
    /// When not empty: each row's region, shown as a swatch of its colour after the first cell.
    std::vector<int> row_region;
  };
  std::vector<Table> tables;
  /// report.html: a region id per sample (patches), drawn on the part in turn colours under this
  /// caption; empty: no picture.
  std::vector<Index> sample_region;
  std::string region_caption, region_file;  // "patches_front.png"

  bool empty() const { return report_sections.empty() && sample_columns.empty() && sample_region.empty(); }
};

struct PlanResult {
  Mesh mesh;
  MeshTopology topology;
  PlanOptions options;
  std::shared_ptr<const DepositionModel> model;
  std::string visibility_backend, visibility_description;
  EvaluatedPoints samples, dense;
  Eigen::VectorXd vertex_thickness_mm, vertex_target_mm, vertex_rel_error;
  CoatingMap coating_map;
  GunState guns;  // the finest level, final
  std::vector<std::uint8_t> on_strip;
  std::vector<Index> level_sizes;  // guns per level, coarsest first
  /// Per level, coarsest first: the guns Turk placed, those dropped (no admissible distance)
  /// and those whose interval is shorter than [d_min, d_max].
  std::vector<AdmissibilitySummary> admissibility;
  OrientationReport orientation;
  Index guns_on_mask = 0;                     // removed from the finest level: their base was masked
  Index mask_rim_samples = 0;                 // masked samples on the mask's rim the objective saw besides `samples`
  std::vector<std::array<Index, 2>> creases;  // edges sharper than options.crease_angle_deg
  RecomputeSummary recompute;                 // the self-check of the sample thickness
  bool guns_input_given = false;              // evaluate: the guns came from a file
  HierarchyResult hierarchy;
  double strip_width_mm = 0, strip_area_mm2 = 0, surface_area_mm2 = 0;
  double total_spray_time_s = 0;
  double deposited_volume_mm3 = 0;                        // ∫ A dA over the workpiece (from the densest point set)
  double transfer_efficiency = 0;                         // deposited / (Q·Σt)
  std::vector<std::pair<std::string, double>> timings_s;  // in phase order
  // The process's peak resident memory (MiB) when a phase of timings_s ended: it only grows, so
  // a phase whose figure rises above the one before it set the new peak.
  std::vector<std::pair<std::string, double>> peak_resident_mib;
  /// Appends to timings_s and, where `at_its_end` (the phase has just ended), to peak_resident_mib.
  void add_timing(const std::string& phase, double seconds, bool at_its_end = true);
  std::vector<std::string> warnings;
  OutputAdditions additions;
};

double default_relative_decrease(SolverKind kind);
int default_max_iterations(SolverKind kind);

/// Phase notices ("sampling", "guns", …) reach `progress` with iteration 0.
PlanResult plan(Mesh mesh, const PlanOptions& options, const ProgressFn& progress = {});

/// The steps of plan(), for callers that solve in their own way (the distributed coordinator).
struct PlanSetup {
  PlanResult result;             // mesh, options, model, samples, timings so far
  std::vector<GunLevel> levels;  // coarsest first
  std::unique_ptr<OcclusionBackend> backend;
};
/// Samples, gun surface and levels, the occlusion backend.
PlanSetup prepare_plan(Mesh mesh, const PlanOptions& options, const ProgressFn& progress = {});
/// With result.guns set: the visibility at the final distances, the coating and statistics at
/// the samples, on the dense set and at the vertices, and the totals.
void finish_plan(PlanResult& result, OcclusionBackend& backend, const ProgressFn& progress = {});

/// Simulates a given gun set on the workpiece (`sprayplan evaluate`).
PlanResult evaluate(Mesh mesh, GunState guns, std::vector<std::uint8_t> on_strip, const PlanOptions& options,
                    const ProgressFn& progress = {});

/// "embree", "egl" or "brute-force"; Error(kUsage) for another name, Error(kEnvironment) when
/// the backend cannot start here. `threads` bounds the EGL contexts (0: one per OpenMP thread);
/// a worker with one thread wants one context, not one per core.
std::unique_ptr<OcclusionBackend> make_occlusion_backend(const std::string& name, const Mesh& occluders,
                                                         int threads = 0);

}  // namespace sprayplan
