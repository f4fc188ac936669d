#pragma once
// The hierarchical solve of SPEC §4 (paper §5.4) with iterated weighted least squares (§5.2).
//
// Levels are generated independently (guns.h), coarsest first. The coarsest level starts at the
// paper's initialisation: d = (d_min + d_max)/2 and the one common time t* that minimises Z_e.
// Each finer level takes d and t from the previous one by Shepard interpolation over the k = 6
// nearest coarse base points (d as a distance), t scaled by c = N_coarse/N_fine; then c is
// corrected as one global factor (closed form: Z is quadratic in it), then per gun by descent
// on the time block with 0 < c_i ≤ 1 (t_i at most its interpolated time), then the level is
// solved. Visibility is recomputed at each level's starting distances. On the finest level, the
// weighted least squares rounds follow: w_i ← w_i·|S_i − A_i|, clamped to [0.1, 10] × the mean,
// renormalised to mean 1, solved again warm-started, as long as the maximum error over the
// interior samples improves (at most wls_rounds rounds); the best round is kept.

#include <functional>
#include <string>
#include <vector>

#include "sprayplan/coating.h"
#include "sprayplan/guns.h"
#include "sprayplan/objective.h"
#include "sprayplan/solver.h"
#include "sprayplan/statistics.h"
#include "sprayplan/visibility.h"

namespace sprayplan {

struct HierarchyOptions {
  double distance_min_mm = 32.5;
  double distance_max_mm = 65;
  ObjectiveOptions objective;
  SolverOptions solver;
  int wls_rounds = 5;           // weighted rounds after the plain solve, at most
  int wls_max_iterations = 50;  // per weighted round
  /// The weighted rounds' minimiser, and its stopping test when it is not solver.kind's.
  /// L-BFGS-B after Gauss–Newton levels: 50 of its iterations move a round as far as the judge
  /// keeps; a round solved to convergence by Gauss–Newton overshoots there (docs/solvers.md).
  SolverKind wls_solver = SolverKind::kLbfgsb;
  double wls_relative_decrease = 1e-5;
  /// Iteration limit of the levels coarser than the finest; < 0: solver.max_iterations.
  int coarse_max_iterations = -1;
  /// After Gauss–Newton on a coarse level, this many iterations of wls_solver (L-BFGS-B when
  /// that is Gauss–Newton too); 0: none.
  int coarse_polish_iterations = 0;
  /// The last level of this call is a coarse level solved alone (the coordinator's global coarse
  /// level): the coarse iteration limit and polish apply to it (weighted rounds: wls_rounds).
  bool last_is_coarse = false;
  double wls_weight_min = 0.1;  // clamp, × the mean weight
  double wls_weight_max = 10;
  int correction_iterations = 20;  // per-gun time correction after a transfer
  /// A sample counts (weighs in Z, the WLS rounds and their maximum) when some gun can coat it
  /// at this fraction of nominal_influence at mid distance (reach.h); 0: any pair.
  double reach_min_fraction = 0;

  bool validate(std::string* error) const;
};

struct ProgressEvent {
  std::string phase;  // "level", "correction", "wls"
  int level = 0;      // 0 = coarsest
  int levels = 0;
  int round = 0;  // WLS round (0 = plain least squares)
  int iteration = 0;
  double objective = 0;
  double max_abs_rel_error = 0;  // over all samples, at the current iterate
  /// Events a log should show as a line (workers seen, patches assigned, reassigned, done):
  /// the line, without a prefix; empty for phase notices and iterations.
  std::string detail = {};
};
using ProgressFn = std::function<void(const ProgressEvent&)>;

struct LevelReport {
  int level = 0;
  double spacing_mm = 0;
  Index guns = 0;
  std::int64_t pairs = 0;
  Index unreached_samples = 0;  // samples no gun of this level reaches: they do not count in Z
  VisibilitySummary visibility;
  double transfer_scale = 1;     // N_coarse/N_fine (1 on the coarsest level)
  double global_correction = 1;  // c*/c: the closed-form correction of the transferred times
  double initial_time_s = 0;     // t* on the coarsest level
  SolverSummary correction;      // per-gun correction (finer levels)
  SolverSummary solve;
  SolverSummary polish;  // after a Gauss–Newton solve of a coarse level (coarse_polish_iterations)
  double seconds = 0;
};

struct WlsRound {
  int round = 0;
  SolverSummary solve;
  double interior_mean_abs_rel_error = 0;
  double interior_max_abs_rel_error = 0;
  bool judged_apart = false;  // the two figures are the judge set's, not the samples'
};

struct HierarchyResult {
  GunState guns;  // the finest level, final values
  std::vector<LevelReport> levels;
  std::vector<WlsRound> wls;  // round 0 is the plain solve of the finest level
  int kept_round = 0;
  Eigen::VectorXd weights;  // of the kept round
  std::int64_t pair_evaluations = 0;
  /// Gauss–Newton's products: pairs passed over the kept f and ∂f/∂d, no deposition evaluated.
  std::int64_t jacobian_pair_passes = 0;
};

/// Visibility of the samples from a level's guns at the given distances (the candidate cones
/// over each gun's own interval, level.interval).
using VisibilityFn = std::function<PairSet(const GunLevel& level, const Eigen::VectorXd& distance, VisibilitySummary*)>;

struct SampleData {
  const Points& position;
  const Points& normal;
  const Eigen::VectorXd& target_mm;
  const std::vector<std::uint8_t>& interior;  // chooses the WLS round; all samples when none is interior
  const Eigen::VectorXd* background_mm = nullptr;
  /// A factor on each sample's term in Z_e (Objective::scale_importance); null: all 1.
  const Eigen::VectorXd* importance = nullptr;
};

/// The first level's start when it continues a coarser solve done elsewhere (the coordinator's
/// global coarse level): the Shepard-transferred distances and (unscaled) times, and c = N/N'.
struct LevelStart {
  Eigen::VectorXd distance_mm, time_s;
  double scale = 1;
};

/// A point set drawn independently of the samples (targets, interior mask and the visibility
/// of its points) that judges the weighted rounds in their place. Judged at the samples, each
/// round lowers the maximum the solver sees while the error between the samples grows: on the
/// hat section round 2 was kept at the samples' interior maximum 3.9 % (round 0: 5.6 %), with a
/// dense mean of 1.07 % and maximum 9.3 %, against 0.86 % and 8.1 % for round 0.
struct JudgeSet {
  const Points& position;
  const Points& normal;
  const Eigen::VectorXd& target_mm;
  const std::vector<std::uint8_t>& interior;
  VisibilityFn visibility;
};

/// With options.solver.kind == kNone, only the finest level is set up (the initial cover).
/// With `start`, levels[0] is treated as a transferred level (scale, global and per-gun
/// correction, solve) instead of starting from the paper's initialisation. With `judge`, the
/// weighted rounds are kept while the interior maximum over the judge's points (reachable by
/// the same rule) improves, instead of over the samples'.
HierarchyResult solve_hierarchy(const DepositionModel& model, const SampleData& samples,
                                const std::vector<GunLevel>& levels, const VisibilityFn& visibility,
                                const HierarchyOptions& options, const ProgressFn& progress = {},
                                const LevelStart* start = nullptr, const JudgeSet* judge = nullptr);

struct WlsOutcome {
  std::vector<WlsRound> rounds;  // rounds[0] is `first`, the solve before any reweighting
  int kept_round = 0;
  Eigen::VectorXd weights;  // of the kept round (the objective is left holding them)
};

/// The weighted least squares rounds of SPEC §4 from the solution (d, t) that `first` reached
/// with weights `w`: w_i ← w_i·|S_i − A_i|, clamped, renormalised, solved again warm-started,
/// while the interior maximum error improves (at most `rounds`); d, t end at the best round.
/// Samples that no gun reaches (no pair) keep weight 0 and stay out of the maximum: their
/// error is not the solver's to fix. With `judge`, a round's interior figures are what it
/// returns for (d, t) (an independent point set's), not the samples'.
using RoundJudge = std::function<ErrorStats(const Eigen::VectorXd& d, const Eigen::VectorXd& t)>;
WlsOutcome weighted_rounds(Objective& objective, Eigen::VectorXd& d, Eigen::VectorXd& t,
                           const std::vector<std::uint8_t>& interior, Eigen::VectorXd w, const SolverSummary& first,
                           int rounds, const HierarchyOptions& options, const Bounds& bounds,
                           const std::function<bool(int, const IterationRecord&)>& report = {},
                           const RoundJudge& judge = {});

/// Shepard transfer of d and t from one level's guns to another's base points (k nearest).
void transfer_level(const Points& from_base, const Eigen::VectorXd& from_d, const Eigen::VectorXd& from_t,
                    const Points& to_base, Eigen::VectorXd& to_d, Eigen::VectorXd& to_t, int k = 6);

}  // namespace sprayplan
