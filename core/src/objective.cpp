#include "sprayplan/objective.h"

#include <cmath>
#include <sstream>

namespace sprayplan {

bool ObjectiveOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(cd >= 0) || !std::isfinite(cd)) why << "cd must be a finite number >= 0, got " << cd;
  else if (!(ct >= 0) || !std::isfinite(ct)) why << "ct must be a finite number >= 0, got " << ct;
  else if (neighbours < 1 || neighbours > 64) why << "neighbours must lie in [1, 64], got " << neighbours;
  else if (!(neighbour_max_angle_deg > 0 && neighbour_max_angle_deg <= 180))
    why << "neighbour_max_angle_deg must lie in (0, 180], got " << neighbour_max_angle_deg;
  else if (!(mask_tolerance_mm > 0) || !std::isfinite(mask_tolerance_mm))
    why << "mask_tolerance_mm must be a positive number of mm, got " << mask_tolerance_mm;
  else if (!(mask_equivalent_error > 0) || !std::isfinite(mask_equivalent_error))
    why << "mask_equivalent_error must be a positive fraction, got " << mask_equivalent_error;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

Objective::Objective(const DepositionModel& model, const Points& sp, const Points& sn, Eigen::VectorXd target,
                     const Points& base, const Points& dir, PairSet pairs, const ObjectiveOptions& opt)
    : model_(model),
      position_(sp),
      normal_(sn),
      base_(base),
      dir_(dir),
      target_(std::move(target)),
      pairs_(std::move(pairs)) {
  const Index m = num_samples(), n = num_guns();
  background_ = Eigen::VectorXd::Zero(m);
  by_sample_ = transpose(pairs_, m);
  double positive = 0;
  Index coated = 0;
  for (Index i = 0; i < m; ++i)
    if (target_[i] > 0) positive += target_[i], ++coated;
  s_mean_ = coated > 0 ? positive / coated : 1.0;
  const double mask_weight = std::pow(opt.mask_equivalent_error * s_mean_ / opt.mask_tolerance_mm, 2);
  importance_ = Eigen::VectorXd::Ones(m);
  for (Index i = 0; i < m; ++i)
    if (!(target_[i] > 0)) importance_[i] = mask_weight;
  set_weights(Eigen::VectorXd::Ones(m));
  nb_ = nearest_others_alike(base_, dir_, opt.neighbour_max_angle_deg, opt.neighbours);
  const int k = nb_.k;
  c_d0_.assign(static_cast<size_t>(n), 0.0);
  w_dnormal_.assign(nb_.index.size(), 0.0);
  for (Index j = 0; j < n; ++j) {
    for (int q = 0; q < k; ++q) {
      const size_t r = static_cast<size_t>(j) * k + q;
      const Index l = nb_.index[r];
      if (l < 0) continue;
      c_d0_[j] += nb_.weight[r] * (base_.row(l) - base_.row(j)).dot(dir_.row(j));
      w_dnormal_[r] = nb_.weight[r] * dir_.row(l).dot(dir_.row(j));
    }
  }
  const double gap = nb_.gap_mean > 0 ? nb_.gap_mean : 1.0;
  cd_ = opt.cd / gap;
  ct_ = opt.ct / gap;
  f_.resize(pairs_.samples.size());
  fp_.resize(pairs_.samples.size());
  geometry_.resize(pairs_.samples.size());
#pragma omp parallel for schedule(dynamic, 64)
  for (Index j = 0; j < n; ++j) {
    const Eigen::Vector3d b = base_.row(j), nj = dir_.row(j);
    for (std::int64_t p = pairs_.offsets[j]; p < pairs_.offsets[j + 1]; ++p) {
      const Index i = pairs_.samples[p];
      const Eigen::Vector3d u = position_.row(i).transpose() - b, mi = normal_.row(i);
      const double un = u.dot(nj);
      const Eigen::Vector3d lateral = u - un * nj;
      geometry_[p] = {static_cast<float>(un), static_cast<float>(lateral.squaredNorm()), static_cast<float>(u.dot(mi)),
                      static_cast<float>(nj.dot(mi))};
    }
  }
}

void Objective::set_weights(Eigen::VectorXd w) {
  weight_ = std::move(w);
  effective_ = weight_.cwiseProduct(importance_);
}
void Objective::scale_importance(const Eigen::VectorXd& factor) {
  importance_ = importance_.cwiseProduct(factor);
  effective_ = weight_.cwiseProduct(importance_);
}
void Objective::set_background(Eigen::VectorXd b) { background_ = std::move(b); }

void Objective::hold_means(const Eigen::VectorXd& d, const Eigen::VectorXd& t) {
  d_mean_ = d.size() ? d.mean() : 1.0;
  t_mean_ = t.size() ? t.mean() : 1.0;
  if (!(d_mean_ > 0)) d_mean_ = 1.0;
  // All times zero (nothing sprayed yet) would make Z_t undefined; any scale will do then.
  if (!(t_mean_ > 0)) t_mean_ = 1.0;
}

void Objective::compute_influences(const Eigen::VectorXd& d, bool derivative) const {
  const Index n = num_guns();
#pragma omp parallel for schedule(dynamic, 64)
  for (Index j = 0; j < n; ++j) {
    const double dj = d[j];
    for (std::int64_t p = pairs_.offsets[j]; p < pairs_.offsets[j + 1]; ++p) {
      const PairGeometry& g = geometry_[p];
      const double ra = dj - g.un;
      f_[p] = model_.influence_from_products<true>(g.q + ra * ra, ra, g.um - dj * g.nm, g.nm,
                                                   derivative ? &fp_[p] : nullptr);
    }
  }
  pair_evaluations_ += pairs_.size();
}

void Objective::accumulate_thickness(const Eigen::VectorXd& t, Eigen::VectorXd& a) const {
  const Index m = num_samples();
  a.resize(m);
  const double q = model_.flow_rate();
#pragma omp parallel for schedule(static)
  for (Index i = 0; i < m; ++i) {
    double s = 0;
    for (std::int64_t k = by_sample_.offsets[i]; k < by_sample_.offsets[i + 1]; ++k)
      s += f_[by_sample_.pair[k]] * t[by_sample_.gun[k]];
    a[i] = background_[i] + q * s;
  }
}

double Objective::data_term(const Eigen::VectorXd& a) const {
  const Index m = num_samples();
  if (m == 0) return 0;
  double s = 0;
  for (Index i = 0; i < m; ++i) {
    const double r = (target_[i] - a[i]) / s_mean_;
    s += effective_[i] * r * r;
  }
  return s / m;
}

double Objective::smoothness(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd* gd,
                             Eigen::VectorXd* gt, double* zd, double* zt) const {
  const Index n = num_guns();
  const int k = nb_.k;
  if (n == 0) {
    *zd = *zt = 0;
    return 0;
  }
  Eigen::VectorXd ed(n), et(n);
  for (Index j = 0; j < n; ++j) {
    // A gun with no neighbour (none alike across a crease) has no smoothness term, not a pull to 0.
    if (nb_.index[static_cast<size_t>(j) * k] < 0) {
      ed[j] = et[j] = 0;
      continue;
    }
    double dint = c_d0_[j], tint = 0;
    for (int q = 0; q < k; ++q) {
      const size_t r = static_cast<size_t>(j) * k + q;
      const Index l = nb_.index[r];
      if (l < 0) continue;
      dint += w_dnormal_[r] * d[l];
      tint += nb_.weight[r] * t[l];
    }
    ed[j] = d[j] - dint;
    et[j] = t[j] - tint;
  }
  *zd = ed.squaredNorm() / (n * d_mean_ * d_mean_);
  *zt = et.squaredNorm() / (n * t_mean_ * t_mean_);
  if (gd && gt) {
    // ∂/∂x of (1/N) Σ_j (e_j/mean)² with e = (I − W) x: (2/(N mean²)) (I − W)ᵀ e.
    const double sd = 2.0 * cd_ / (n * d_mean_ * d_mean_), st = 2.0 * ct_ / (n * t_mean_ * t_mean_);
    for (Index j = 0; j < n; ++j) {
      (*gd)[j] += sd * ed[j];
      (*gt)[j] += st * et[j];
    }
    for (Index j = 0; j < n; ++j)
      for (int q = 0; q < k; ++q) {
        const size_t r = static_cast<size_t>(j) * k + q;
        const Index l = nb_.index[r];
        if (l < 0) continue;
        (*gd)[l] -= sd * w_dnormal_[r] * ed[j];
        (*gt)[l] -= st * nb_.weight[r] * et[j];
      }
  }
  return cd_ * *zd + ct_ * *zt;
}

Objective::Terms Objective::evaluate(const Eigen::VectorXd& d, const Eigen::VectorXd& t) const {
  return evaluate(d, t, nullptr, nullptr, nullptr);
}

Objective::Terms Objective::evaluate(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd* gd,
                                     Eigen::VectorXd* gt, std::vector<Index>* m_k) const {
  const bool grad = gd && gt;
  compute_influences(d, grad);
  Eigen::VectorXd& a = last_a_;
  accumulate_thickness(t, a);
  Terms terms;
  terms.ze = data_term(a);
  const Index n = num_guns(), m = num_samples();
  if (grad) {
    gd->setZero(n);
    gt->setZero(n);
    const double scale = m > 0 ? 2.0 * model_.flow_rate() / (m * s_mean_ * s_mean_) : 0.0;
    Eigen::VectorXd r(m);
    for (Index i = 0; i < m; ++i) r[i] = scale * effective_[i] * (a[i] - target_[i]);
    if (m_k) m_k->assign(static_cast<size_t>(n), 0);
#pragma omp parallel for schedule(dynamic, 64)
    for (Index j = 0; j < n; ++j) {
      double st = 0, sd = 0;
      Index count = 0;
      for (std::int64_t p = pairs_.offsets[j]; p < pairs_.offsets[j + 1]; ++p) {
        const double ri = r[pairs_.samples[p]];
        st += ri * f_[p];
        sd += ri * fp_[p];
        count += f_[p] > 0 ? 1 : 0;
      }
      (*gt)[j] = st;
      (*gd)[j] = sd * t[j];
      if (m_k) (*m_k)[j] = count;
    }
  }
  terms.z = terms.ze + smoothness(d, t, gd, gt, &terms.zd, &terms.zt);
  return terms;
}

void Objective::curvature_diagonal(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd& hd,
                                   Eigen::VectorXd& ht) const {
  compute_influences(d, true);
  const Index n = num_guns(), m = num_samples();
  hd.setZero(n);
  ht.setZero(n);
  const double q = model_.flow_rate();
  const double scale = m > 0 ? 2.0 * q * q / (m * s_mean_ * s_mean_) : 0.0;
#pragma omp parallel for schedule(dynamic, 64)
  for (Index j = 0; j < n; ++j) {
    double sd = 0, st = 0;
    for (std::int64_t p = pairs_.offsets[j]; p < pairs_.offsets[j + 1]; ++p) {
      const double w = effective_[pairs_.samples[p]];
      st += w * f_[p] * f_[p];
      sd += w * fp_[p] * fp_[p];
    }
    ht[j] = scale * st;
    hd[j] = scale * sd * t[j] * t[j];
  }
  if (n == 0) return;
  // Smoothness: diag of (2/(N mean²)) (I − W)ᵀ(I − W) = (2/(N mean²)) Σ_j (δ_jk − W_jk)².
  const int k = nb_.k;
  const double sd = 2.0 * cd_ / (n * d_mean_ * d_mean_), st = 2.0 * ct_ / (n * t_mean_ * t_mean_);
  for (Index j = 0; j < n; ++j) {
    if (nb_.index[static_cast<size_t>(j) * k] < 0) continue;
    hd[j] += sd;
    ht[j] += st;
    for (int q2 = 0; q2 < k; ++q2) {
      const size_t r = static_cast<size_t>(j) * k + q2;
      const Index l = nb_.index[r];
      if (l < 0) continue;
      hd[l] += sd * w_dnormal_[r] * w_dnormal_[r];
      ht[l] += st * nb_.weight[r] * nb_.weight[r];
    }
  }
}

Eigen::VectorXd Objective::thickness(const Eigen::VectorXd& d, const Eigen::VectorXd& t) const {
  compute_influences(d, false);
  Eigen::VectorXd a;
  accumulate_thickness(t, a);
  return a;
}

double Objective::best_common_time(const Eigen::VectorXd& d) const {
  compute_influences(d, false);
  Eigen::VectorXd a;
  accumulate_thickness(Eigen::VectorXd::Ones(num_guns()), a);
  a -= background_;  // the deposit per second of common time
  double num = 0, den = 0;
  for (Index i = 0; i < num_samples(); ++i) {
    num += effective_[i] * (target_[i] - background_[i]) * a[i];
    den += effective_[i] * a[i] * a[i];
  }
  return den > 0 ? std::max(0.0, num / den) : 0.0;
}

double Objective::best_time_scale(const Eigen::VectorXd& d, const Eigen::VectorXd& t) const {
  compute_influences(d, false);
  Eigen::VectorXd a;
  accumulate_thickness(t, a);
  a -= background_;
  const Index m = num_samples();
  if (m == 0) return 1.0;
  double num = 0, den = 0;
  for (Index i = 0; i < m; ++i) {
    num += effective_[i] * (target_[i] - background_[i]) * a[i];
    den += effective_[i] * a[i] * a[i];
  }
  const double norm = 1.0 / (m * s_mean_ * s_mean_);
  double zd, zt;
  smoothness(d, t, nullptr, nullptr, &zd, &zt);
  // Z(c) = norm Σ w (S − B − c a)² + C_t c² Z_t(t) + const: minimal where the derivative vanishes.
  const double curvature = norm * den + ct_ * zt;
  return curvature > 0 ? std::max(0.0, norm * num / curvature) : 1.0;
}

}  // namespace sprayplan
