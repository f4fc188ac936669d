#pragma once
// The objective of SPEC §3 (paper §5.2) over the sparse visible pairs:
//   Z = Z_e + C_d·Z_d + C_t·Z_t,
//   Z_e = (1/M) Σ_i w_i ((S_i − A_i)/S_mean)²,  A_i = B_i + Q Σ_j f_ij(d_j) t_j,
//   Z_d = (1/N) Σ_j ((d_j − d_j,int)/d_mean)²,   Z_t = (1/N) Σ_j ((t_j − t_j,int)/t_mean)²,
// S_mean is the mean of the positive targets. A sample with target 0 is masked (masks.h): its
// term is weighed by (e_mask·S_mean/τ)², so that a deposit of the mask tolerance τ costs what a
// relative error of e_mask costs elsewhere (the relative error is undefined at a zero target).
// With t_j,int = Σ_k w_jk t_k and d_j,int = (Σ_k w_jk g_k − b_j)·n_j over the k = 6 nearest
// other guns (Shepard weights), C_d = c_d/gap_mean, C_t = c_t/gap_mean, and d_mean, t_mean held
// fixed during a descent (hold_means). B_i is a fixed background deposit (zero unless a patch
// carries the deposit of guns outside it). Both smoothness terms are linear in d and t inside the
// square, so their gradients are exact sparse matrix products; the data term's gradient runs
// through ∂f/∂d of the deposition model.
//
// Evaluation is O(pairs + M + N·k) in one pass over the pairs (pair kernel below), parallel
// over fixed blocks of samples with no atomics: the same bits for any thread count. An Objective
// keeps scratch buffers: use one object from one thread at a time.

#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/deposition.h"
#include "sprayplan/neighbours.h"
#include "sprayplan/visibility.h"

namespace sprayplan {

struct ObjectiveOptions {
  double cd = 5;  // c_d: C_d = c_d / gap_mean (1/mm), paper §6
  double ct = 5;  // c_t: C_t = c_t / gap_mean
  int neighbours = 6;
  /// N_j holds only guns whose direction is within this angle of n_j (degrees): the smoothness
  /// then stops at creases, where neighbouring guns face different faces. 180: any (the paper).
  double neighbour_max_angle_deg = 180;
  /// τ, the deposit masked samples may take (mm), and e_mask, the relative error elsewhere that
  /// costs as much. 3: a deposit of τ weighs like missing three times the target, so that the
  /// mask holds τ at its rim (measured on a door skin: 1 gave 1.7 τ at the rim, 3 gave 0.5 τ)
  /// while the coating ramps down only within a footprint diameter of the mask.
  double mask_tolerance_mm = 0.01;
  double mask_equivalent_error = 3.0;
  /// The pair kernel in single precision (geometry, tables, f and ∂f/∂d in float; every sum in
  /// double): the optimiser's. The budget, against the same kernel in double (false), measured in
  /// tests/test_objective.cpp: the thickness within 2e-6 of itself, Z within 1e-6, ∂Z/∂t within
  /// 1e-5 of its largest component, ∂Z/∂d within 1e-6 but for the few guns with a pair on a table
  /// segment's edge (2e-4: the step between the segments' slopes). Both kernels read tables
  /// resampled against tan θ and cos θ_imp, within 1e-5 of the deposition model's thickness.
  /// What is reported (the final simulation, the statistics, samples.csv) never runs through
  /// this kernel: it is the model's, in double. false: Z smooth enough for finite differences.
  bool single_precision = true;

  bool validate(std::string* error) const;
};

class Objective {
 public:
  struct Terms {
    double z = 0, ze = 0, zd = 0, zt = 0;
  };

  /// samples: positions and unit normals (#M × 3), targets S (#M, mm); guns: base points and
  /// unit directions (#N × 3); pairs: the visible pairs (compute_visibility) of these guns.
  Objective(const DepositionModel& model, const Points& sample_position, const Points& sample_normal,
            Eigen::VectorXd target_mm, const Points& gun_base, const Points& gun_direction, PairSet pairs,
            const ObjectiveOptions& options);

  /// w_i of the weighted least squares (mean 1); all ones initially.
  void set_weights(Eigen::VectorXd weights);
  const Eigen::VectorXd& weights() const { return weight_; }
  /// Multiplies each sample's importance (1, or the mask weight) by factor_i: a sample that
  /// stands for less surface than the others (the mask's rim row, planner.cpp) weighs less.
  void scale_importance(const Eigen::VectorXd& factor);
  /// B_i, the deposit of guns that are not variables here (mm); zero initially.
  void set_background(Eigen::VectorXd background_mm);
  /// Fixes d_mean and t_mean at the means of d and t (SPEC §3: level-wide, held per descent).
  void hold_means(const Eigen::VectorXd& d, const Eigen::VectorXd& t);

  Terms evaluate(const Eigen::VectorXd& d, const Eigen::VectorXd& t) const;
  /// Also ∂Z/∂d and ∂Z/∂t (exact), and, when asked, M_k: the number of samples with f_ik > 0.
  Terms evaluate(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd* grad_d, Eigen::VectorXd* grad_t,
                 std::vector<Index>* m_k = nullptr) const;

  /// The Gauss–Newton diagonal of ∂²Z (data term through f and ∂f/∂d, smoothness exactly):
  /// the per-variable curvature L-BFGS-B is preconditioned with.
  void curvature_diagonal(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd& hd,
                          Eigen::VectorXd& ht) const;

  /// Gauss–Newton (Z is a sum of squares, SPEC §3): Z and its gradient as evaluate() gives
  /// them, and f_ij and ∂f_ij/∂d_j of every pair kept (in float), so that the products below
  /// multiply by the Gauss–Newton matrix at (d, t) without evaluating the deposition again.
  /// Counts as one pair evaluation per pair; a later linearise() replaces the kept point.
  Terms linearise(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd& grad_d,
                  Eigen::VectorXd& grad_t) const;
  /// (hd, ht) = H·(vd, vt) at the last linearise(), H = ∂²Z with the data term's second
  /// derivatives of A dropped (its Gauss–Newton part, (2/(M S_mean²)) Σ_i w_i ∇A_i ∇A_iᵀ) and
  /// the smoothness terms' exact. One pass over the kept pairs, the same bits for any thread
  /// count. The weights are those set now.
  void gauss_newton_product(const Eigen::VectorXd& vd, const Eigen::VectorXd& vt, Eigen::VectorXd& hd,
                            Eigen::VectorXd& ht) const;
  /// diag(H) at the last linearise() (what curvature_diagonal() gives there).
  void gauss_newton_diagonal(Eigen::VectorXd& hd, Eigen::VectorXd& ht) const;
  /// Pairs passed by gauss_newton_product and gauss_newton_diagonal so far (no f evaluated).
  std::int64_t jacobian_pair_passes() const { return jacobian_passes_; }

  /// A_i, background included.
  Eigen::VectorXd thickness(const Eigen::VectorXd& d, const Eigen::VectorXd& t) const;
  /// τ* minimising Z_e with every t_j = τ at distances d (closed form; SPEC §4's initialisation).
  double best_common_time(const Eigen::VectorXd& d) const;
  /// c* minimising Z(d, c·t) (closed form: Z_e and Z_t are quadratic in c, Z_d does not depend
  /// on it); the global correction of the hierarchy transfer.
  double best_time_scale(const Eigen::VectorXd& d, const Eigen::VectorXd& t) const;

  Index num_guns() const { return static_cast<Index>(base_.rows()); }
  Index num_samples() const { return static_cast<Index>(position_.rows()); }
  const PairSet& pairs() const { return pairs_; }
  const Neighbourhood& neighbourhood() const { return nb_; }
  double gap_mean() const { return nb_.gap_mean; }
  double c_d_per_mm() const { return cd_; }
  double c_t_per_mm() const { return ct_; }
  double d_mean() const { return d_mean_; }
  double t_mean() const { return t_mean_; }
  const Eigen::VectorXd& target() const { return target_; }
  /// A_i at the most recent evaluation (for progress reports).
  const Eigen::VectorXd& last_thickness() const { return last_a_; }
  /// Influence evaluations f_ij so far (the work measure of the paper's Fig. 3).
  std::int64_t pair_evaluations() const { return pair_evaluations_; }
  /// Blocks of samples the pair kernel is cut into (see below): the unit of its parallelism.
  Index kernel_blocks() const { return static_cast<Index>(blocks_.size()); }

 private:
  enum class Pass { kThickness, kGradient, kCurvature, kLinearise };
  enum class Product { kMultiply, kDiagonal };
  // Over the kept f and ∂f/∂d: per gun, Σ_i w_i f_ij u_i and Σ_i w_i ∂f_ij u_i with
  // u_i = Σ_j (f_ij vt_j + ∂f_ij t_j vd_j) (kMultiply), or Σ_i w_i f_ij² and Σ_i w_i ∂f_ij²
  // (kDiagonal), into gun_t_ and gun_d_.
  void jacobian_pass(Product mode, const Eigen::VectorXd& vd, const Eigen::VectorXd& vt) const;
  void gauss_newton_pass(Product mode, const Eigen::VectorXd& vd, const Eigen::VectorXd& vt, Eigen::VectorXd& hd,
                         Eigen::VectorXd& ht) const;
  // e = (I − W) x per block, minus the bases' offset c_d0 in the distance block when `offset`
  // (Z_d's residual; without it, the linear part its Hessian is made of).
  void smoothing_residuals(const Eigen::VectorXd& d, const Eigen::VectorXd& t, bool offset, Eigen::VectorXd& ed,
                           Eigen::VectorXd& et) const;
  // g += (I − W)ᵀ (s·e), per block.
  void add_smoothing_transpose(double sd, double st, const Eigen::VectorXd& ed, const Eigen::VectorXd& et,
                               Eigen::VectorXd& gd, Eigen::VectorXd& gt) const;
  void smoothness_diagonal(Eigen::VectorXd& hd, Eigen::VectorXd& ht) const;
  void smoothness_product(const Eigen::VectorXd& vd, const Eigen::VectorXd& vt, Eigen::VectorXd& hd,
                          Eigen::VectorXd& ht) const;
  // One pass over every pair: A_i (into `a`, background included), and per gun, by `mode`,
  // Σ_i r_i f_ij and Σ_i r_i ∂f_ij/∂d_j (gradient; r_i from A_i as each sample completes) or
  // Σ_i w_i f_ij² and Σ_i w_i (∂f_ij/∂d_j)² (curvature), into gun_t_ and gun_d_.
  void pass(Pass mode, const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd& a,
            std::vector<Index>* m_k) const;
  template <class Real>
  void pass_blocks(Pass mode, const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd& a, Index* m_k) const;
  void build_kernel(const ObjectiveOptions& opt);
  double data_term(const Eigen::VectorXd& a) const;
  double smoothness(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd* grad_d,
                    Eigen::VectorXd* grad_t, double* zd, double* zt) const;

  const DepositionModel& model_;
  Points position_, normal_, base_, dir_;
  Eigen::VectorXd target_, weight_, background_;
  Eigen::VectorXd importance_;  // 1, or the mask weight of a masked sample
  Eigen::VectorXd effective_;   // weight_ ⊙ importance_: what every sum over samples uses
  PairSet pairs_;
  Neighbourhood nb_;
  std::vector<double> c_d0_;       // Σ_k w_jk (b_k − b_j)·n_j
  std::vector<double> w_dnormal_;  // w_jk (n_k·n_j)
  double s_mean_ = 1, d_mean_ = 1, t_mean_ = 1, cd_ = 0, ct_ = 0;

  // The pair kernel. The pairs are held by sample, the samples in Morton order of their
  // positions, cut into blocks of about kBlockPairs pairs: a block is a compact patch that sees
  // a few hundred guns, which it numbers locally. Its pass gathers their d and t into local
  // arrays, evaluates its pairs in one branch-free loop that vectorises, completes each sample's
  // A_i and r_i, and scatters r_i·f into the block's own per-gun sums; a gun's total then adds
  // its blocks' sums in block order. No atomics, and the same sums in the same order whatever
  // thread runs which block. Per pair, with u = s_i − b_j: u·n_j, ℓ = |u − (u·n_j) n_j| (the
  // distance from the gun's axis), w = u·m_i − (n_j·m_i)(u·n_j) and n_j·m_i, so that r = u − d·n_j
  // gives r·a = d − u·n, tan θ = ℓ/(r·a) and r·m = w − (n·m)(r·a) without touching the points. H is tabulated against
  // tan θ and c·ζ against c = cos θ_imp (both resampled from the model's tables, which are
  // linear in θ and θ_imp), so each is read with one linear interpolation and no acos.
  struct Block {
    std::int64_t pair_begin, pair_end;  // internal pair order
    Index sample_begin, sample_end;     // positions in sample_order_
    std::int64_t gun_begin, gun_end;    // its guns in block_gun_ (and its sums' slots)
  };
  template <class Real>
  struct PairSoa {
    std::vector<Real> un, ell, w, nm;
    std::vector<Real> h, g;  // tables: (value, slope per segment) per segment
  };
  std::vector<Block> blocks_;
  std::vector<Index> sample_order_;             // internal → original sample
  std::vector<std::int64_t> sample_pairs_;      // #M + 1: sample_order_[s]'s pairs in internal order
  std::vector<std::int32_t> local_gun_;         // per pair: its gun in its block's list
  std::vector<Index> block_gun_;                // per block slot: the global gun
  std::vector<std::int64_t> gun_slot_offsets_;  // #N + 1, into gun_slot_
  std::vector<std::int64_t> gun_slot_;          // a gun's block slots, in block order
  PairSoa<float> soa_f_;
  PairSoa<double> soa_d_;
  bool single_ = true;
  std::int64_t max_block_pairs_ = 0;
  double tan_gamma_ = 0, h_scale_ = 0, g_scale_ = 0;  // segments per unit of tan θ and of c
  mutable std::vector<double> slot_t_, slot_d_;       // per block slot
  mutable std::vector<std::int32_t> slot_n_;
  mutable std::vector<double> gun_t_, gun_d_;  // per gun, after the reduction
  mutable Eigen::VectorXd last_a_;
  mutable std::int64_t pair_evaluations_ = 0;
  // The last linearise(): f and ∂f/∂d per pair (internal order) and t there.
  mutable std::vector<float> lin_;  // (f, ∂f/∂d) per pair
  mutable Eigen::VectorXd lin_t_;
  mutable std::vector<double> slot_v_;  // per block slot: the products' two sums, interleaved
  mutable std::int64_t jacobian_passes_ = 0;
};

}  // namespace sprayplan
