#include "sprayplan/objective.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <sstream>

namespace sprayplan {

namespace {

// Table sizes of the pair kernel. H against tan θ: 2048 segments over [0, tan γ] are 4 per
// segment of the model's 512 in θ, so the resampled line leaves the model's by under 1e-6 of H
// (its kinks are the model's, cut short). c·ζ against cos θ_imp: 4096 segments over [0, 1]; the
// model's ζ bends at 1° steps, and a bend cut short by a segment of c costs at most its slope
// change times a quarter segment (2e-5 of ζ at the default's 30° and 60° bends, and only for
// pairs within a segment of them).
constexpr int kProfileSegments = 2048;
constexpr int kImpactSegments = 4096;
// Pairs per block: the block's scratch (f and ∂f/∂d, 64 KiB in float) stays in L2, it sees a
// few hundred guns (a few percent of its pairs' worth of slots to reduce), and the B-pillar's
// finest level has about 100 blocks, enough for two threads to balance under a neighbour's load.
constexpr std::int64_t kBlockPairs = 8192;

template <class Real>
struct KernelArgs {
  const Real *un, *ell, *w, *nm;
  const std::int32_t* gun;  // local
  const Real* d;            // local distances
  const Real *h, *g;        // (value, slope) per segment
  Real h_scale, g_scale, tan_gamma;
};

// f and ∂f/∂d (SPEC §2, as DepositionModel::influence_from_products) for `count` pairs, with
// the cone and the back face as selects instead of branches, so that the loop vectorises (the
// tables are gathers). A pair outside gets f = ∂f/∂d = 0 from the same arithmetic on safe values.
template <class Real, bool Deriv>
inline __attribute__((always_inline)) void pair_loop(const KernelArgs<Real>& a, std::int64_t count, Real* __restrict f,
                                                     Real* __restrict fp) {
  const Real* __restrict un = a.un;
  const Real* __restrict ell = a.ell;
  const Real* __restrict wm = a.w;
  const Real* __restrict nm = a.nm;
  const std::int32_t* __restrict gun = a.gun;
  const Real* __restrict dl = a.d;
  const Real* __restrict ht = a.h;
  const Real* __restrict gt = a.g;
  const Real hs = a.h_scale, gs = a.g_scale, tg = a.tan_gamma, tg2 = 2 * a.tan_gamma;
  for (std::int64_t k = 0; k < count; ++k) {
    const Real d = dl[gun[k]];
    const Real ra = d - un[k];  // r·a: the depth along the axis
    const Real l = ell[k];
    const Real nmk = nm[k], wk = wm[k];
    // Within twice the cone's tan θ, or else outside it: then a stand-in depth keeps tan θ
    // below 1, so that the table indices below stay small integers.
    const bool ahead = l < tg2 * ra;
    const Real ras = ahead ? ra : l + Real(1);
    const Real inv_ra = Real(1) / ras;
    const Real x = l * inv_ra;  // tan θ
    const Real inv_rho2 = Real(1) / (l * l + ras * ras);
    const Real inv_rho = std::sqrt(inv_rho2);
    const Real c = (nmk * ras - wk) * inv_rho;  // cos θ_imp = −r·m/ρ, r·m = w − (n·m)(r·a)
    // & not &&, and clamps on the integers: branch-free, which the vectoriser needs.
    const bool in = ahead & (x <= tg) & (c > Real(0));
    const Real xs = x * hs, cs = c * gs;
    std::int32_t ih = static_cast<std::int32_t>(xs), ig = static_cast<std::int32_t>(cs);
    ih = ih < kProfileSegments - 1 ? ih : kProfileSegments - 1;
    ig = ig < kImpactSegments - 1 ? ig : kImpactSegments - 1;
    ig = ig > 0 ? ig : 0;
    const Real hslope = ht[2 * ih + 1], gslope = gt[2 * ig + 1];
    const Real h = ht[2 * ih] + (xs - static_cast<Real>(ih)) * hslope;
    const Real g = gt[2 * ig] + (cs - static_cast<Real>(ig)) * gslope;
    const Real fv = h * g * inv_rho2;
    f[k] = in ? fv : Real(0);
    if constexpr (Deriv) {
      // dtanθ/dd = −tanθ/(r·a); d(1/ρ²)/dd = −2(r·a)/ρ⁴; dcosθ_imp/dd = (n·m − cosθ_imp cosθ)/ρ
      // = ((n·m) ℓ² + (r·a) w)/ρ³, which has no difference of near-equal terms (n·m and
      // cosθ_imp cosθ are both near 1 below the gun: float would keep 2 digits of it).
      const Real dx = -x * inv_ra;
      const Real dc = (nmk * l * l + ras * wk) * inv_rho2 * inv_rho;
      const Real v = (hslope * hs * dx * g + h * gslope * gs * dc) * inv_rho2 - Real(2) * fv * ras * inv_rho2;
      fp[k] = in ? v : Real(0);
    }
  }
}

// One clone per x86-64 level, picked at load time: the same IEEE operations in every clone (the
// project compiles without FP contraction), so the same bits on every machine. Not under
// ThreadSanitizer: the instrumented ifunc resolver runs before its runtime and crashes.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__ELF__) && !defined(__SANITIZE_THREAD__)
#define SPRAYPLAN_KERNEL_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define SPRAYPLAN_KERNEL_CLONES
#endif

SPRAYPLAN_KERNEL_CLONES void pair_kernel(const KernelArgs<float>& a, std::int64_t count, float* f, float* fp) {
  if (fp)
    pair_loop<float, true>(a, count, f, fp);
  else
    pair_loop<float, false>(a, count, f, fp);
}
SPRAYPLAN_KERNEL_CLONES void pair_kernel(const KernelArgs<double>& a, std::int64_t count, double* f, double* fp) {
  if (fp)
    pair_loop<double, true>(a, count, f, fp);
  else
    pair_loop<double, false>(a, count, f, fp);
}

std::uint64_t spread_bits(std::uint64_t v) {  // 21 bits to every third of 63
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

// Samples along a Morton curve of their positions: consecutive samples are near one another, so
// a run of them is a compact patch and sees few guns.
std::vector<Index> morton_order(const Points& p) {
  const Index m = static_cast<Index>(p.rows());
  std::vector<Index> order(static_cast<size_t>(m));
  std::iota(order.begin(), order.end(), 0);
  if (m == 0) return order;
  const Eigen::RowVector3d lo = p.colwise().minCoeff(), hi = p.colwise().maxCoeff();
  const double extent = std::max((hi - lo).maxCoeff(), 1e-300);
  std::vector<std::uint64_t> code(static_cast<size_t>(m));
  for (Index i = 0; i < m; ++i) {
    std::uint64_t c = 0;
    for (int ax = 0; ax < 3; ++ax) {
      const double u = std::clamp((p(i, ax) - lo[ax]) / extent, 0.0, 1.0);
      c |= spread_bits(static_cast<std::uint64_t>(u * 2097151.0)) << ax;
    }
    code[static_cast<size_t>(i)] = c;
  }
  std::sort(order.begin(), order.end(), [&](Index a, Index b) {
    return code[static_cast<size_t>(a)] != code[static_cast<size_t>(b)]
               ? code[static_cast<size_t>(a)] < code[static_cast<size_t>(b)]
               : a < b;
  });
  return order;
}

}  // namespace

bool ObjectiveOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (!(cd >= 0) || !std::isfinite(cd))
    why << "cd must be a finite number >= 0, got " << cd;
  else if (!(ct >= 0) || !std::isfinite(ct))
    why << "ct must be a finite number >= 0, got " << ct;
  else if (neighbours < 1 || neighbours > 64)
    why << "neighbours must lie in [1, 64], got " << neighbours;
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
  build_kernel(opt);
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

void Objective::smoothing_residuals(const Eigen::VectorXd& d, const Eigen::VectorXd& t, bool offset,
                                    Eigen::VectorXd& ed, Eigen::VectorXd& et) const {
  const Index n = num_guns();
  const int k = nb_.k;
  ed.resize(n);
  et.resize(n);
  for (Index j = 0; j < n; ++j) {
    // A gun with no neighbour (none alike across a crease) has no smoothness term, not a pull to 0.
    if (nb_.index[static_cast<size_t>(j) * k] < 0) {
      ed[j] = et[j] = 0;
      continue;
    }
    double dint = offset ? c_d0_[j] : 0.0, tint = 0;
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
}

void Objective::add_smoothing_transpose(double sd, double st, const Eigen::VectorXd& ed, const Eigen::VectorXd& et,
                                        Eigen::VectorXd& gd, Eigen::VectorXd& gt) const {
  const Index n = num_guns();
  const int k = nb_.k;
  for (Index j = 0; j < n; ++j) {
    gd[j] += sd * ed[j];
    gt[j] += st * et[j];
  }
  for (Index j = 0; j < n; ++j)
    for (int q = 0; q < k; ++q) {
      const size_t r = static_cast<size_t>(j) * k + q;
      const Index l = nb_.index[r];
      if (l < 0) continue;
      gd[l] -= sd * w_dnormal_[r] * ed[j];
      gt[l] -= st * nb_.weight[r] * et[j];
    }
}

double Objective::smoothness(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd* gd,
                             Eigen::VectorXd* gt, double* zd, double* zt) const {
  const Index n = num_guns();
  if (n == 0) {
    *zd = *zt = 0;
    return 0;
  }
  Eigen::VectorXd ed, et;
  smoothing_residuals(d, t, true, ed, et);
  *zd = ed.squaredNorm() / (n * d_mean_ * d_mean_);
  *zt = et.squaredNorm() / (n * t_mean_ * t_mean_);
  if (gd && gt) {
    // ∂/∂x of (1/N) Σ_j (e_j/mean)² with e = (I − W) x: (2/(N mean²)) (I − W)ᵀ e.
    add_smoothing_transpose(2.0 * cd_ / (n * d_mean_ * d_mean_), 2.0 * ct_ / (n * t_mean_ * t_mean_), ed, et, *gd, *gt);
  }
  return cd_ * *zd + ct_ * *zt;
}

Objective::Terms Objective::evaluate(const Eigen::VectorXd& d, const Eigen::VectorXd& t) const {
  return evaluate(d, t, nullptr, nullptr, nullptr);
}

void Objective::build_kernel(const ObjectiveOptions& opt) {
  single_ = opt.single_precision;
  const Index m = num_samples(), n = num_guns();
  const PairsBySample by = transpose(pairs_, m);
  sample_order_ = morton_order(position_);
  const std::int64_t np = pairs_.size();
  sample_pairs_.assign(static_cast<size_t>(m) + 1, 0);
  local_gun_.resize(static_cast<size_t>(np));
  std::vector<std::int64_t> stamp(static_cast<size_t>(n), -1);
  std::vector<std::int32_t> local(static_cast<size_t>(n));
  blocks_.clear();
  block_gun_.clear();
  std::int64_t k = 0;
  for (Index s = 0; s < m;) {
    Block b{k, k, s, s, static_cast<std::int64_t>(block_gun_.size()), 0};
    const std::int64_t id = static_cast<std::int64_t>(blocks_.size());
    while (s < m && (b.pair_end - b.pair_begin < kBlockPairs || s == b.sample_begin)) {
      const Index i = sample_order_[static_cast<size_t>(s)];
      for (std::int64_t q = by.offsets[i]; q < by.offsets[i + 1]; ++q, ++k) {
        const Index j = by.gun[q];
        if (stamp[j] != id) {
          stamp[j] = id;
          local[j] = static_cast<std::int32_t>(block_gun_.size() - static_cast<size_t>(b.gun_begin));
          block_gun_.push_back(j);
        }
        local_gun_[k] = local[j];
      }
      sample_pairs_[static_cast<size_t>(s) + 1] = k;
      b.pair_end = k;
      b.sample_end = ++s;
    }
    b.gun_end = static_cast<std::int64_t>(block_gun_.size());
    max_block_pairs_ = std::max(max_block_pairs_, b.pair_end - b.pair_begin);
    blocks_.push_back(b);
  }
  // A gun's slots in block order: its total adds them in that order, whoever filled them.
  gun_slot_offsets_.assign(static_cast<size_t>(n) + 1, 0);
  for (Index j : block_gun_) ++gun_slot_offsets_[static_cast<size_t>(j) + 1];
  std::partial_sum(gun_slot_offsets_.begin(), gun_slot_offsets_.end(), gun_slot_offsets_.begin());
  gun_slot_.resize(block_gun_.size());
  std::vector<std::int64_t> fill(gun_slot_offsets_.begin(), gun_slot_offsets_.end() - 1);
  for (size_t slot = 0; slot < block_gun_.size(); ++slot)
    gun_slot_[fill[block_gun_[slot]]++] = static_cast<std::int64_t>(slot);
  slot_t_.assign(block_gun_.size(), 0.0);
  slot_d_.assign(block_gun_.size(), 0.0);
  slot_n_.assign(block_gun_.size(), 0);
  gun_t_.assign(static_cast<size_t>(n), 0.0);
  gun_d_.assign(static_cast<size_t>(n), 0.0);

  // The tables, resampled from the model's by its own interpolation (exact acos and atan).
  tan_gamma_ = model_.tan_opening();
  h_scale_ = kProfileSegments / tan_gamma_;
  g_scale_ = kImpactSegments;
  std::vector<double> hv(kProfileSegments + 1), gv(kImpactSegments + 1);
  for (int q = 0; q <= kProfileSegments; ++q) hv[q] = model_.profile(std::atan(q / h_scale_));
  for (int q = 0; q <= kImpactSegments; ++q) {
    const double c = static_cast<double>(q) / kImpactSegments;
    gv[q] = c * model_.efficiency(std::acos(c));
  }
  auto fill_soa = [&](auto& soa) {
    using Real = typename std::decay_t<decltype(soa.un)>::value_type;
    soa.h.resize(2 * kProfileSegments);
    soa.g.resize(2 * kImpactSegments);
    for (int q = 0; q < kProfileSegments; ++q)
      soa.h[2 * q] = static_cast<Real>(hv[q]), soa.h[2 * q + 1] = static_cast<Real>(hv[q + 1] - hv[q]);
    for (int q = 0; q < kImpactSegments; ++q)
      soa.g[2 * q] = static_cast<Real>(gv[q]), soa.g[2 * q + 1] = static_cast<Real>(gv[q + 1] - gv[q]);
    soa.un.resize(static_cast<size_t>(np));
    soa.ell.resize(static_cast<size_t>(np));
    soa.w.resize(static_cast<size_t>(np));
    soa.nm.resize(static_cast<size_t>(np));
#pragma omp parallel for schedule(dynamic, 256)
    for (Index s = 0; s < m; ++s) {
      const Index i = sample_order_[static_cast<size_t>(s)];
      const Eigen::Vector3d si = position_.row(i), mi = normal_.row(i);
      // Sample i's pairs, in internal order, are its pairs by sample in gun order: the guns come
      // from the transpose, not from a copy of them per pair.
      const std::int64_t q0 = by.offsets[i] - sample_pairs_[s];
      for (std::int64_t p = sample_pairs_[s]; p < sample_pairs_[s + 1]; ++p) {
        const Index j = by.gun[q0 + p];
        const Eigen::Vector3d nj = dir_.row(j), u = si - base_.row(j).transpose();
        const double un = u.dot(nj);
        soa.un[p] = static_cast<Real>(un);
        soa.ell[p] = static_cast<Real>((u - un * nj).norm());
        const double nm = nj.dot(mi);
        soa.w[p] = static_cast<Real>(u.dot(mi) - nm * un);
        soa.nm[p] = static_cast<Real>(nm);
      }
    }
  };
  if (single_)
    fill_soa(soa_f_);
  else
    fill_soa(soa_d_);
}

template <class Real>
void Objective::pass_blocks(Pass mode, const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd& a,
                            Index* m_k) const {
  const bool count = m_k != nullptr;
  const PairSoa<Real>& soa = [&]() -> const PairSoa<Real>& {
    if constexpr (std::is_same_v<Real, float>)
      return soa_f_;
    else
      return soa_d_;
  }();
  const Index m = num_samples();
  const double q = model_.flow_rate();
  const double scale = m > 0 ? 2.0 * q / (m * s_mean_ * s_mean_) : 0.0;
  const bool deriv = mode != Pass::kThickness;
  const Index nblocks = static_cast<Index>(blocks_.size());
#pragma omp parallel
  {
    std::vector<Real> f(static_cast<size_t>(max_block_pairs_)), fp(deriv ? static_cast<size_t>(max_block_pairs_) : 0);
    std::vector<Real> dl;
    std::vector<double> tl;
#pragma omp for schedule(dynamic, 1)
    for (Index bi = 0; bi < nblocks; ++bi) {
      const Block& b = blocks_[static_cast<size_t>(bi)];
      const std::int64_t ng = b.gun_end - b.gun_begin, pb = b.pair_begin;
      dl.resize(static_cast<size_t>(ng));
      tl.resize(static_cast<size_t>(ng));
      for (std::int64_t l = 0; l < ng; ++l) {
        const Index j = block_gun_[static_cast<size_t>(b.gun_begin + l)];
        dl[l] = static_cast<Real>(d[j]);
        tl[l] = t[j];
      }
      const KernelArgs<Real> args{soa.un.data() + pb,
                                  soa.ell.data() + pb,
                                  soa.w.data() + pb,
                                  soa.nm.data() + pb,
                                  local_gun_.data() + pb,
                                  dl.data(),
                                  soa.h.data(),
                                  soa.g.data(),
                                  static_cast<Real>(h_scale_),
                                  static_cast<Real>(g_scale_),
                                  static_cast<Real>(tan_gamma_)};
      pair_kernel(args, b.pair_end - pb, f.data(), deriv ? fp.data() : nullptr);
      if (mode == Pass::kLinearise) {
        float* __restrict out = lin_.data() + 2 * pb;
        for (std::int64_t k = 0; k < b.pair_end - pb; ++k)
          out[2 * k] = static_cast<float>(f[k]), out[2 * k + 1] = static_cast<float>(fp[k]);
      }
      double* __restrict st = slot_t_.data() + b.gun_begin;
      double* __restrict sd = slot_d_.data() + b.gun_begin;
      std::int32_t* __restrict sn = slot_n_.data() + b.gun_begin;
      if (deriv) {
        std::fill(st, st + ng, 0.0);
        std::fill(sd, sd + ng, 0.0);
        if (count) std::fill(sn, sn + ng, 0);
      }
      const std::int32_t* lg = local_gun_.data() + pb;
      for (Index s = b.sample_begin; s < b.sample_end; ++s) {
        const Index i = sample_order_[static_cast<size_t>(s)];
        const std::int64_t k0 = sample_pairs_[s] - pb, k1 = sample_pairs_[s + 1] - pb;
        // Four partial sums: a single one would wait on every add.
        double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
        std::int64_t k = k0;
        for (; k + 4 <= k1; k += 4) {
          s0 += static_cast<double>(f[k]) * tl[lg[k]];
          s1 += static_cast<double>(f[k + 1]) * tl[lg[k + 1]];
          s2 += static_cast<double>(f[k + 2]) * tl[lg[k + 2]];
          s3 += static_cast<double>(f[k + 3]) * tl[lg[k + 3]];
        }
        for (; k < k1; ++k) s0 += static_cast<double>(f[k]) * tl[lg[k]];
        const double ai = background_[i] + q * ((s0 + s1) + (s2 + s3));
        a[i] = ai;
        if (mode == Pass::kGradient || mode == Pass::kLinearise) {
          const double r = scale * effective_[i] * (ai - target_[i]);
          for (k = k0; k < k1; ++k) {
            st[lg[k]] += r * static_cast<double>(f[k]);
            sd[lg[k]] += r * static_cast<double>(fp[k]);
          }
          if (count)
            for (k = k0; k < k1; ++k) sn[lg[k]] += f[k] > 0 ? 1 : 0;
        } else if (mode == Pass::kCurvature) {
          const double w = effective_[i];
          for (k = k0; k < k1; ++k) {
            const double fk = f[k], pk = fp[k];
            st[lg[k]] += w * fk * fk;
            sd[lg[k]] += w * pk * pk;
          }
        }
      }
    }
    // Each gun's total from its blocks' slots, in block order (after the loop's barrier).
    if (deriv) {
      const Index n = num_guns();
      // Dynamic: beside a busy neighbour a thread that lost its core takes fewer guns.
#pragma omp for schedule(dynamic, 1024)
      for (Index j = 0; j < n; ++j) {
        double tsum = 0, dsum = 0;
        Index c = 0;
        for (std::int64_t e = gun_slot_offsets_[j]; e < gun_slot_offsets_[j + 1]; ++e) {
          tsum += slot_t_[gun_slot_[e]];
          dsum += slot_d_[gun_slot_[e]];
          if (count) c += slot_n_[gun_slot_[e]];
        }
        gun_t_[j] = tsum;
        gun_d_[j] = dsum;
        if (count) m_k[j] = c;
      }
    }
  }
}

void Objective::pass(Pass mode, const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd& a,
                     std::vector<Index>* m_k) const {
  a.resize(num_samples());
  const bool count = m_k && mode == Pass::kGradient;
  if (mode == Pass::kLinearise) {
    lin_.resize(2 * static_cast<size_t>(pairs_.size()));
    lin_t_ = t;
  }
  if (count) m_k->assign(static_cast<size_t>(num_guns()), 0);
  if (single_)
    pass_blocks<float>(mode, d, t, a, count ? m_k->data() : nullptr);
  else
    pass_blocks<double>(mode, d, t, a, count ? m_k->data() : nullptr);
  pair_evaluations_ += pairs_.size();
}

Objective::Terms Objective::evaluate(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd* gd,
                                     Eigen::VectorXd* gt, std::vector<Index>* m_k) const {
  const bool grad = gd && gt;
  Eigen::VectorXd& a = last_a_;
  pass(grad ? Pass::kGradient : Pass::kThickness, d, t, a, m_k);
  Terms terms;
  terms.ze = data_term(a);
  const Index n = num_guns();
  if (grad) {
    gd->resize(n);
    gt->resize(n);
    for (Index j = 0; j < n; ++j) {
      (*gt)[j] = gun_t_[j];
      (*gd)[j] = gun_d_[j] * t[j];
    }
  }
  terms.z = terms.ze + smoothness(d, t, gd, gt, &terms.zd, &terms.zt);
  return terms;
}

Objective::Terms Objective::linearise(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd& gd,
                                      Eigen::VectorXd& gt) const {
  Eigen::VectorXd& a = last_a_;
  pass(Pass::kLinearise, d, t, a, nullptr);
  Terms terms;
  terms.ze = data_term(a);
  const Index n = num_guns();
  gd.resize(n);
  gt.resize(n);
  for (Index j = 0; j < n; ++j) {
    gt[j] = gun_t_[j];
    gd[j] = gun_d_[j] * t[j];
  }
  terms.z = terms.ze + smoothness(d, t, &gd, &gt, &terms.zd, &terms.zt);
  return terms;
}

void Objective::jacobian_pass(Product mode, const Eigen::VectorXd& vd, const Eigen::VectorXd& vt) const {
  const Index nblocks = static_cast<Index>(blocks_.size());
  const bool multiply = mode == Product::kMultiply;
  slot_v_.resize(2 * block_gun_.size());
  // Interleaved: a pair reads its (f, ∂f) in one load, its gun's (v_t, t·v_d) and its slot's two
  // sums in one line each. The guns of one sample are distinct, so its scatter has no conflicts.
#pragma omp parallel
  {
    std::vector<double> vl;
#pragma omp for schedule(dynamic, 1)
    for (Index bi = 0; bi < nblocks; ++bi) {
      const Block& b = blocks_[static_cast<size_t>(bi)];
      const std::int64_t ng = b.gun_end - b.gun_begin, pb = b.pair_begin;
      double* __restrict sv = slot_v_.data() + 2 * b.gun_begin;
      std::fill(sv, sv + 2 * ng, 0.0);
      if (multiply) {
        vl.resize(2 * static_cast<size_t>(ng));
        for (std::int64_t l = 0; l < ng; ++l) {
          const Index j = block_gun_[static_cast<size_t>(b.gun_begin + l)];
          vl[2 * l] = vt[j];
          vl[2 * l + 1] = vd[j] * lin_t_[j];  // ∂A_i/∂d_j = Q ∂f_ij t_j
        }
      }
      const std::int32_t* __restrict lg = local_gun_.data() + pb;
      const float* __restrict jf = lin_.data() + 2 * pb;
      const double* __restrict v = vl.data();
      for (Index s = b.sample_begin; s < b.sample_end; ++s) {
        const Index i = sample_order_[static_cast<size_t>(s)];
        const std::int64_t k0 = sample_pairs_[s] - pb, k1 = sample_pairs_[s + 1] - pb;
        const double w = effective_[i];
        if (multiply) {
          // Four partial sums, as in the pass: one would wait on every add.
          double u0 = 0, u1 = 0, u2 = 0, u3 = 0;
          std::int64_t k = k0;
          for (; k + 2 <= k1; k += 2) {
            const std::int64_t l = 2 * static_cast<std::int64_t>(lg[k]), l2 = 2 * static_cast<std::int64_t>(lg[k + 1]);
            u0 += static_cast<double>(jf[2 * k]) * v[l];
            u1 += static_cast<double>(jf[2 * k + 1]) * v[l + 1];
            u2 += static_cast<double>(jf[2 * k + 2]) * v[l2];
            u3 += static_cast<double>(jf[2 * k + 3]) * v[l2 + 1];
          }
          for (; k < k1; ++k) {
            const std::int64_t l = 2 * static_cast<std::int64_t>(lg[k]);
            u0 += static_cast<double>(jf[2 * k]) * v[l];
            u1 += static_cast<double>(jf[2 * k + 1]) * v[l + 1];
          }
          const double r = w * ((u0 + u2) + (u1 + u3));
          for (k = k0; k < k1; ++k) {
            const std::int64_t l = 2 * static_cast<std::int64_t>(lg[k]);
            sv[l] += r * static_cast<double>(jf[2 * k]);
            sv[l + 1] += r * static_cast<double>(jf[2 * k + 1]);
          }
        } else {
          for (std::int64_t k = k0; k < k1; ++k) {
            const std::int64_t l = 2 * static_cast<std::int64_t>(lg[k]);
            const double fk = jf[2 * k], pk = jf[2 * k + 1];
            sv[l] += w * fk * fk;
            sv[l + 1] += w * pk * pk;
          }
        }
      }
    }
    const Index n = num_guns();
#pragma omp for schedule(dynamic, 1024)
    for (Index j = 0; j < n; ++j) {
      double tsum = 0, dsum = 0;
      for (std::int64_t e = gun_slot_offsets_[j]; e < gun_slot_offsets_[j + 1]; ++e) {
        tsum += slot_v_[2 * gun_slot_[e]];
        dsum += slot_v_[2 * gun_slot_[e] + 1];
      }
      gun_t_[j] = tsum;
      gun_d_[j] = dsum;
    }
  }
  jacobian_passes_ += pairs_.size();
}

void Objective::smoothness_product(const Eigen::VectorXd& vd, const Eigen::VectorXd& vt, Eigen::VectorXd& hd,
                                   Eigen::VectorXd& ht) const {
  // (2 C/(N mean²)) (I − W)ᵀ(I − W) v: the smoothness terms are quadratic, this is exact.
  const Index n = num_guns();
  if (n == 0) return;
  Eigen::VectorXd ed, et;
  smoothing_residuals(vd, vt, false, ed, et);
  add_smoothing_transpose(2.0 * cd_ / (n * d_mean_ * d_mean_), 2.0 * ct_ / (n * t_mean_ * t_mean_), ed, et, hd, ht);
}

void Objective::gauss_newton_pass(Product mode, const Eigen::VectorXd& vd, const Eigen::VectorXd& vt,
                                  Eigen::VectorXd& hd, Eigen::VectorXd& ht) const {
  const Index n = num_guns(), m = num_samples();
  hd.setZero(n);
  ht.setZero(n);
  if (n == 0) return;
  if (m > 0 && !lin_.empty()) {
    jacobian_pass(mode, vd, vt);
    const double q = model_.flow_rate();
    const double scale = 2.0 * q * q / (m * s_mean_ * s_mean_);
    // ∂A_i/∂d_j = Q ∂f_ij t_j: once in a product's column, squared on the diagonal.
    const bool square = mode == Product::kDiagonal;
    for (Index j = 0; j < n; ++j) {
      ht[j] = scale * gun_t_[j];
      hd[j] = scale * gun_d_[j] * lin_t_[j] * (square ? lin_t_[j] : 1.0);
    }
  }
  if (mode == Product::kDiagonal)
    smoothness_diagonal(hd, ht);
  else
    smoothness_product(vd, vt, hd, ht);
}

void Objective::gauss_newton_product(const Eigen::VectorXd& vd, const Eigen::VectorXd& vt, Eigen::VectorXd& hd,
                                     Eigen::VectorXd& ht) const {
  gauss_newton_pass(Product::kMultiply, vd, vt, hd, ht);
}

void Objective::gauss_newton_diagonal(Eigen::VectorXd& hd, Eigen::VectorXd& ht) const {
  const Eigen::VectorXd none;  // the diagonal multiplies nothing
  gauss_newton_pass(Product::kDiagonal, none, none, hd, ht);
}

void Objective::curvature_diagonal(const Eigen::VectorXd& d, const Eigen::VectorXd& t, Eigen::VectorXd& hd,
                                   Eigen::VectorXd& ht) const {
  Eigen::VectorXd a;
  pass(Pass::kCurvature, d, t, a, nullptr);
  const Index n = num_guns(), m = num_samples();
  hd.resize(n);
  ht.resize(n);
  const double q = model_.flow_rate();
  const double scale = m > 0 ? 2.0 * q * q / (m * s_mean_ * s_mean_) : 0.0;
  for (Index j = 0; j < n; ++j) {
    ht[j] = scale * gun_t_[j];
    hd[j] = scale * gun_d_[j] * t[j] * t[j];
  }
  smoothness_diagonal(hd, ht);
}

void Objective::smoothness_diagonal(Eigen::VectorXd& hd, Eigen::VectorXd& ht) const {
  const Index n = num_guns();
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
  Eigen::VectorXd a;
  pass(Pass::kThickness, d, t, a, nullptr);
  return a;
}

double Objective::best_common_time(const Eigen::VectorXd& d) const {
  Eigen::VectorXd a;
  pass(Pass::kThickness, d, Eigen::VectorXd::Ones(num_guns()), a, nullptr);
  a -= background_;  // the deposit per second of common time
  double num = 0, den = 0;
  for (Index i = 0; i < num_samples(); ++i) {
    num += effective_[i] * (target_[i] - background_[i]) * a[i];
    den += effective_[i] * a[i] * a[i];
  }
  return den > 0 ? std::max(0.0, num / den) : 0.0;
}

double Objective::best_time_scale(const Eigen::VectorXd& d, const Eigen::VectorXd& t) const {
  Eigen::VectorXd a;
  pass(Pass::kThickness, d, t, a, nullptr);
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
