#pragma once
// Minimisers of the objective (SPEC §4).
//
// kDescent is the paper's steepest descent (§5.3) with SPEC §4's corrections: the exact
// gradient, scaled per gun by M/M_k (M_k = samples with f_ik > 0) as a whole — dividing only the
// data sum by M_k, as the paper's text reads, leaves a fixed point that is not a minimum of Z and
// makes the smoothing depend on the part's size; this departure is deliberate. The distance and
// time steps −α·Z·v_d/|v_d|² and −α·Z·v_t/|v_t|² are taken together from one iterate with one α,
// projected onto the bounds; when Z does not decrease, α halves and the iteration retries.
// α starts at 1 at every call.
//
// kLbfgsb is a quasi-Newton method with bounds (LBFGSpp's L-BFGS-B) on the same Z and gradient,
// in variables scaled by the held means; run to convergence it is the reference.
//
// kGaussNewton uses that Z is a sum of squares: at each iterate one pass over the pairs gives Z,
// its gradient and the pairs' f and ∂f/∂d (Objective::linearise); the step solves
// (H + λ·diag H) p = −g over the variables not held at a bound, H the Gauss–Newton matrix, by
// conjugate gradients preconditioned with diag H, each product one pass over the kept pairs
// with no deposition evaluated (Objective::gauss_newton_product). The step is projected onto
// the bounds and halved until Z falls by the Armijo rule; λ shrinks after a full step and grows
// after a halved one. Z_e is quadratic in t and the smoothness terms are quadratic in d and t,
// so the model is exact but for f's dependence on d: a handful of iterations do what hundreds
// of gradient steps do.

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sprayplan/objective.h"

namespace sprayplan {

enum class SolverKind { kNone, kDescent, kLbfgsb, kGaussNewton };
/// "none", "descent", "lbfgsb", "gauss-newton"
std::optional<SolverKind> parse_solver(std::string_view name);
std::string_view solver_name(SolverKind kind);

enum class Termination {
  kStepTooSmall,  // descent: α fell below min_step
  kStalled,       // Z fell by less than relative_decrease over `window` iterations
  kMaxIterations,
  kConverged,         // L-BFGS-B: projected gradient below tolerance
  kLineSearchFailed,  // L-BFGS-B could not find a decrease along its direction
  kCancelled,         // the callback asked to stop
  kNothingToDo,       // no variables
};
std::string_view termination_name(Termination t);

struct IterationRecord {
  int iteration = 0;
  Objective::Terms terms;
  double alpha = 0;  // descent step factor; L-BFGS-B: 0
  double seconds = 0;
};

struct SolverOptions {
  SolverKind kind = SolverKind::kLbfgsb;
  int max_iterations = 500;
  double min_step = 1e-6;           // α threshold of the descent
  double relative_decrease = 1e-7;  // over `window` iterations
  int window = 10;
  bool move_distance = true;  // false: the distance block stays put
  bool move_time = true;
  int lbfgs_memory = 10;
  /// L-BFGS-B: iterations of LBFGSpp's primal–dual active-set loop that refines the subspace
  /// step against the bounds. 0: the step of the unconstrained subspace problem projected onto
  /// the box, as in Byrd et al.'s L-BFGS-B, with LBFGSpp's descent checks. Each loop iteration
  /// copies the free rows of the L-BFGS matrices (about 20 doubles a free variable) and
  /// factorises them again: on the B-pillar at 5× its area the finest level took 48.6 s with
  /// LBFGSpp's default 10 and 10.4 s with 0, for the same evaluations and errors
  /// (docs/solvers.md).
  int lbfgs_subspace_iterations = 0;
  /// Gauss–Newton: conjugate-gradient iterations per step at most, and the relative residual
  /// (in the preconditioner's norm) at which they stop.
  int cg_max_iterations = 40;
  double cg_tolerance = 0.05;
  double damping = 1e-3;  // λ at the start, relative to diag H
  /// Called after every iteration; return false to stop (kCancelled).
  std::function<bool(const IterationRecord&)> callback;

  bool validate(std::string* error) const;
};

/// Box bounds; empty vectors mean the objective's defaults: d ∈ [d_min, d_max], t ≥ 0.
struct Bounds {
  double d_min = 32.5, d_max = 65;
  Eigen::VectorXd t_max;  // per gun, or empty for +inf
  /// Per-gun distance bounds (each gun's admissible interval, SPEC §2), or empty for
  /// [d_min, d_max].
  Eigen::VectorXd d_lo, d_hi;

  double lo(Index j) const { return d_lo.size() > j ? d_lo[j] : d_min; }
  double hi(Index j) const { return d_hi.size() > j ? d_hi[j] : d_max; }
};

struct SolverSummary {
  std::string solver;
  Termination termination = Termination::kNothingToDo;
  int iterations = 0;
  int evaluations = 0;  // objective evaluations, with or without gradient
  /// Gauss–Newton: products with its matrix (each one pass over the kept pairs, no f evaluated).
  int products = 0;
  Objective::Terms initial, final;
  std::vector<double> history;  // Z after each iteration, the start first
  double seconds = 0;

  std::string brief() const;
};

/// Minimises over d and t in place. Holds the objective's d_mean, t_mean at their values at
/// the start (SPEC §3).
SolverSummary minimise(Objective& objective, Eigen::VectorXd& d, Eigen::VectorXd& t, const Bounds& bounds,
                       const SolverOptions& options);

}  // namespace sprayplan
