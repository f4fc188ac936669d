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
// Evaluation is O(pairs + M + N·k), parallel over guns and then over samples with no atomics:
// deterministic for any thread count. An Objective keeps scratch buffers: use one object from
// one thread at a time.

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

 private:
  void compute_influences(const Eigen::VectorXd& d, bool derivative) const;
  void accumulate_thickness(const Eigen::VectorXd& t, Eigen::VectorXd& a) const;
  double data_term(const Eigen::VectorXd& a) const;
  double smoothness(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd* grad_d,
                    Eigen::VectorXd* grad_t, double* zd, double* zt) const;

  const DepositionModel& model_;
  Points position_, normal_, base_, dir_;
  Eigen::VectorXd target_, weight_, background_;
  Eigen::VectorXd importance_;  // 1, or the mask weight of a masked sample
  Eigen::VectorXd effective_;   // weight_ ⊙ importance_: what every sum over samples uses
  PairSet pairs_;
  PairsBySample by_sample_;
  Neighbourhood nb_;
  std::vector<double> c_d0_;      // Σ_k w_jk (b_k − b_j)·n_j
  std::vector<double> w_dnormal_; // w_jk (n_k·n_j)
  double s_mean_ = 1, d_mean_ = 1, t_mean_ = 1, cd_ = 0, ct_ = 0;
  // Per pair, with u = s_i − b_j: u·n_j, the squared distance q = |u|² − (u·n_j)² from the
  // gun's axis, u·m_i and n_j·m_i. Then r = u − d·n_j gives |r|² = q + (d − u·n)²,
  // r·a = d − u·n and r·m = u·m − d n·m: a few flops per pair on contiguous memory, with no
  // gather of sample points. Single precision (errors ~1e-7 of each term; q kept apart so that
  // it keeps its relative precision near the axis) halves the bytes each evaluation streams,
  // which is what limits two workers sharing a machine's memory.
  struct PairGeometry {
    float un, q, um, nm;
  };
  std::vector<PairGeometry> geometry_;
  mutable std::vector<double> f_, fp_;
  mutable Eigen::VectorXd last_a_;
  mutable std::int64_t pair_evaluations_ = 0;
};

}  // namespace sprayplan
