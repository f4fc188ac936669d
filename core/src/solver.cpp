#include "sprayplan/solver.h"

#include <LBFGSB.h>

#include <chrono>
#include <cmath>
#include <sstream>

#include "sprayplan/stopwatch.h"

namespace sprayplan {

namespace {

void project(Eigen::VectorXd& d, Eigen::VectorXd& t, const Bounds& b) {
  if (b.d_lo.size() == d.size() && b.d_hi.size() == d.size())
    d = d.cwiseMax(b.d_lo).cwiseMin(b.d_hi);
  else
    d = d.cwiseMax(b.d_min).cwiseMin(b.d_max);
  t = t.cwiseMax(0.0);
  if (b.t_max.size() == t.size()) t = t.cwiseMin(b.t_max);
}

bool stalled(const std::vector<double>& h, int window, double rel) {
  if (static_cast<int>(h.size()) <= window) return false;
  const double old = h[h.size() - 1 - static_cast<size_t>(window)], now = h.back();
  return old <= 0 || (old - now) <= rel * old;
}

SolverSummary descent(Objective& obj, Eigen::VectorXd& d, Eigen::VectorXd& t, const Bounds& bounds,
                      const SolverOptions& opt) {
  const auto t0 = Clock::now();
  SolverSummary s;
  s.solver = "descent";
  const Index n = obj.num_guns();
  const double m = static_cast<double>(obj.num_samples());
  Eigen::VectorXd gd, gt, vd(n), vt(n), d1, t1, gd1, gt1;
  std::vector<Index> mk, mk1;
  Objective::Terms z = obj.evaluate(d, t, &gd, &gt, &mk);
  ++s.evaluations;
  s.initial = z;
  s.history.push_back(z.z);
  double alpha = 1.0;
  s.termination = Termination::kMaxIterations;
  for (int it = 1; it <= opt.max_iterations; ++it) {
    // Per-gun scaling M/M_k. A gun that reaches no sample has only smoothness terms; it takes
    // the mean M_k of the others, so its step is neither blown up nor frozen.
    double mk_sum = 0;
    Index mk_count = 0;
    for (Index j = 0; j < n; ++j)
      if (mk[j] > 0) mk_sum += mk[j], ++mk_count;
    const double mk_mean = mk_count ? mk_sum / mk_count : 1.0;
    for (Index j = 0; j < n; ++j) {
      const double scale = m / (mk[j] > 0 ? mk[j] : mk_mean);
      vd[j] = opt.move_distance ? scale * gd[j] : 0.0;
      vt[j] = opt.move_time ? scale * gt[j] : 0.0;
    }
    const double nd = vd.squaredNorm(), nt = vt.squaredNorm();
    if (nd == 0 && nt == 0) {
      s.termination = Termination::kConverged;
      break;
    }
    bool accepted = false;
    while (alpha >= opt.min_step) {
      d1 = d;
      t1 = t;
      if (nd > 0) d1 -= (alpha * z.z / nd) * vd;
      if (nt > 0) t1 -= (alpha * z.z / nt) * vt;
      project(d1, t1, bounds);
      const Objective::Terms z1 = obj.evaluate(d1, t1, &gd1, &gt1, &mk1);
      ++s.evaluations;
      if (z1.z < z.z) {
        d.swap(d1);
        t.swap(t1);
        gd.swap(gd1);
        gt.swap(gt1);
        mk.swap(mk1);
        z = z1;
        accepted = true;
        break;
      }
      alpha *= 0.5;
    }
    if (!accepted) {
      s.termination = Termination::kStepTooSmall;
      break;
    }
    s.iterations = it;
    s.history.push_back(z.z);
    if (opt.callback && !opt.callback({it, z, alpha, seconds_since(t0)})) {
      s.termination = Termination::kCancelled;
      break;
    }
    if (stalled(s.history, opt.window, opt.relative_decrease)) {
      s.termination = Termination::kStalled;
      break;
    }
  }
  s.final = z;
  s.seconds = seconds_since(t0);
  return s;
}

SolverSummary lbfgsb(Objective& obj, Eigen::VectorXd& d, Eigen::VectorXd& t, const Bounds& bounds,
                     const SolverOptions& opt) {
  const auto t0 = Clock::now();
  SolverSummary s;
  s.solver = "lbfgsb";
  const Index n = obj.num_guns();
  // Distances (~50 mm) and times (~0.4 s) differ by orders of magnitude, and the curvature per
  // gun varies with its footprint (walls, boundary strip): precondition each variable by the
  // Gauss-Newton diagonal, x_k = v_k·sqrt(H_kk), which makes every curvature about 1.
  const Index nd = opt.move_distance ? n : 0, nt = opt.move_time ? n : 0;
  Eigen::VectorXd hd, ht;
  obj.curvature_diagonal(d, t, hd, ht);
  auto safe = [](const Eigen::VectorXd& h) {
    const double floor = 1e-12 * std::max(h.maxCoeff(), 1e-300);
    return h.cwiseMax(floor).cwiseSqrt().cwiseInverse().eval();  // the unit of x_k
  };
  const Eigen::VectorXd ud = safe(hd), ut = safe(ht);
  Eigen::VectorXd x(nd + nt), lb(nd + nt), ub(nd + nt);
  for (Index j = 0; j < nd; ++j) {
    x[j] = d[j] / ud[j];
    lb[j] = bounds.lo(j) / ud[j];
    ub[j] = bounds.hi(j) / ud[j];
  }
  for (Index j = 0; j < nt; ++j) {
    x[nd + j] = t[j] / ut[j];
    lb[nd + j] = 0;
    ub[nd + j] = bounds.t_max.size() == n ? bounds.t_max[j] / ut[j] : std::numeric_limits<double>::infinity();
  }
  x = x.cwiseMax(lb).cwiseMin(ub);
  Eigen::VectorXd dd = d, tt = t, gd, gt, best_x = x, last_g = Eigen::VectorXd::Zero(x.size());
  double best = std::numeric_limits<double>::infinity();
  Objective::Terms best_terms;
  bool cancelled = false;
  auto unpack = [&](const Eigen::VectorXd& y) {
    for (Index j = 0; j < nd; ++j) dd[j] = y[j] * ud[j];
    for (Index j = 0; j < nt; ++j) tt[j] = y[nd + j] * ut[j];
  };
  // LBFGSpp's decrease test compares |f_{k−past} − f_k| with δ·max(1, |f|): absolute for a Z of
  // order 1e-5. Scaling Z so that it starts at 1e6 makes the test relative down to Z0·1e-6.
  double scale = 1.0;
  auto f = [&](const Eigen::VectorXd& y, Eigen::VectorXd& g) {
    unpack(y);
    const Objective::Terms z = obj.evaluate(dd, tt, &gd, &gt);
    ++s.evaluations;
    if (s.evaluations == 1) {
      s.initial = z;
      scale = z.z > 0 ? 1e6 / z.z : 1.0;
    }
    g.resize(y.size());
    for (Index j = 0; j < nd; ++j) g[j] = scale * gd[j] * ud[j];
    for (Index j = 0; j < nt; ++j) g[nd + j] = scale * gt[j] * ut[j];
    last_g = g;
    if (z.z < best) {
      best = z.z;
      best_terms = z;
      best_x = y;
      s.history.push_back(z.z);
      ++s.iterations;
      if (opt.callback && !opt.callback({s.iterations, z, 0.0, seconds_since(t0)})) {
        cancelled = true;
        g.setZero();  // makes the solver stop at once: a zero projected gradient
      }
    }
    return scale * z.z;
  };
  if (x.size() == 0) {
    s.termination = Termination::kNothingToDo;
    s.initial = s.final = obj.evaluate(d, t);
    return s;
  }
  LBFGSpp::LBFGSBParam<double> param;
  param.m = opt.lbfgs_memory;
  param.epsilon = 1e-300;  // the gradient test is relative only
  param.epsilon_rel = 1e-8;
  param.past = opt.window;
  param.delta = opt.relative_decrease;
  param.max_iterations = opt.max_iterations;
  param.max_linesearch = 40;
  param.max_submin = opt.lbfgs_subspace_iterations;
  LBFGSpp::LBFGSBSolver<double> solver(param);
  double fx = 0;
  int iterations = -1;
  try {
    iterations = solver.minimize(f, x, fx, lb, ub);
    // LBFGSpp stops on a small projected gradient or on the `past`/`delta` decrease test and
    // does not say which: tell them apart by the last gradient.
    double pg = 0;
    for (Index i = 0; i < x.size(); ++i) {
      const double gi = last_g[i];
      const bool held = (x[i] <= lb[i] && gi > 0) || (x[i] >= ub[i] && gi < 0);
      if (!held) pg = std::max(pg, std::abs(gi));
    }
    s.termination = iterations >= opt.max_iterations                              ? Termination::kMaxIterations
                    : pg <= std::max(param.epsilon, param.epsilon_rel * x.norm()) ? Termination::kConverged
                                                                                  : Termination::kStalled;
  } catch (const std::exception&) {
    // LBFGSpp throws when its line search cannot decrease Z (at the limit of precision, near
    // the minimum): the best point seen stands.
    s.termination = Termination::kLineSearchFailed;
  }
  if (cancelled) s.termination = Termination::kCancelled;
  unpack(best_x);
  d = dd;
  t = tt;
  s.final = best_terms;
  // After a line-search failure LBFGSpp reports no count: the improvements seen stand for it.
  if (iterations >= 0) s.iterations = iterations;
  s.seconds = seconds_since(t0);
  return s;
}

SolverSummary gauss_newton(Objective& obj, Eigen::VectorXd& d, Eigen::VectorXd& t, const Bounds& bounds,
                           const SolverOptions& opt) {
  const auto t0 = Clock::now();
  SolverSummary s;
  s.solver = "gauss-newton";
  const Index n = obj.num_guns();
  const double inf = std::numeric_limits<double>::infinity();
  auto t_hi = [&](Index j) { return bounds.t_max.size() == n ? bounds.t_max[j] : inf; };
  Eigen::VectorXd gd, gt, gd1, gt1, hd, ht, md(n), mt(n), xd(n), xt(n), rd, rt, zd, zt, pd, pt, qd, qt, d1, t1;
  Objective::Terms z = obj.linearise(d, t, gd, gt);
  ++s.evaluations;
  s.initial = z;
  s.history.push_back(z.z);
  double lambda = opt.damping;
  s.termination = Termination::kMaxIterations;
  for (int it = 1; it <= opt.max_iterations; ++it) {
    obj.gauss_newton_diagonal(hd, ht);
    // A variable at a bound whose gradient points out of the box is held there this step.
    for (Index j = 0; j < n; ++j) {
      const bool hold_d = (d[j] <= bounds.lo(j) && gd[j] > 0) || (d[j] >= bounds.hi(j) && gd[j] < 0);
      const bool hold_t = (t[j] <= 0 && gt[j] > 0) || (t[j] >= t_hi(j) && gt[j] < 0);
      md[j] = opt.move_distance && !hold_d ? 1.0 : 0.0;
      mt[j] = opt.move_time && !hold_t ? 1.0 : 0.0;
    }
    // diag H is 0 for a gun that reaches no sample and has no neighbour: nothing moves it.
    const double floor_d = 1e-12 * std::max(hd.maxCoeff(), 1e-300);
    const double floor_t = 1e-12 * std::max(ht.maxCoeff(), 1e-300);
    const Eigen::VectorXd dd = hd.cwiseMax(floor_d), dt = ht.cwiseMax(floor_t);
    const Eigen::VectorXd pre_d = md.cwiseQuotient((1 + lambda) * dd), pre_t = mt.cwiseQuotient((1 + lambda) * dt);
    // Conjugate gradients on (H + λ·diag H) x = −g over the free variables.
    xd.setZero();
    xt.setZero();
    rd = -gd.cwiseProduct(md);
    rt = -gt.cwiseProduct(mt);
    zd = pre_d.cwiseProduct(rd);
    zt = pre_t.cwiseProduct(rt);
    pd = zd;
    pt = zt;
    double rz = rd.dot(zd) + rt.dot(zt);
    const double rz0 = rz;
    if (!(rz0 > 0)) {
      s.termination = Termination::kConverged;
      break;
    }
    for (int k = 0; k < opt.cg_max_iterations; ++k) {
      obj.gauss_newton_product(pd, pt, qd, qt);
      ++s.products;
      qd = (qd + lambda * dd.cwiseProduct(pd)).cwiseProduct(md);
      qt = (qt + lambda * dt.cwiseProduct(pt)).cwiseProduct(mt);
      const double pq = pd.dot(qd) + pt.dot(qt);
      if (!(pq > 0)) break;
      const double a = rz / pq;
      xd += a * pd;
      xt += a * pt;
      rd -= a * qd;
      rt -= a * qt;
      zd = pre_d.cwiseProduct(rd);
      zt = pre_t.cwiseProduct(rt);
      const double rz1 = rd.dot(zd) + rt.dot(zt);
      if (rz1 <= opt.cg_tolerance * opt.cg_tolerance * rz0) break;
      pd = zd + (rz1 / rz) * pd;
      pt = zt + (rz1 / rz) * pt;
      rz = rz1;
    }
    // The model's decrease, −(gᵀx + ½ xᵀ(H + λD)x) = ½(−gᵀx + xᵀr) with r the CG residual: when
    // even the model has nothing left to gain, the point stands.
    const double predicted = 0.5 * (-gd.dot(xd) - gt.dot(xt) + xd.dot(rd) + xt.dot(rt));
    if (!(predicted > opt.relative_decrease * z.z)) {
      s.termination = Termination::kConverged;
      break;
    }
    double alpha = 1.0;
    bool accepted = false;
    while (alpha >= opt.min_step) {
      d1 = d + alpha * xd;
      t1 = t + alpha * xt;
      project(d1, t1, bounds);
      const double slope = gd.dot(d1 - d) + gt.dot(t1 - t);
      const Objective::Terms z1 = obj.linearise(d1, t1, gd1, gt1);
      ++s.evaluations;
      if (z1.z < z.z && z1.z <= z.z + 1e-4 * slope) {
        const double before = z.z;
        d.swap(d1);
        t.swap(t1);
        gd.swap(gd1);
        gt.swap(gt1);
        z = z1;
        accepted = true;
        s.iterations = it;
        s.history.push_back(z.z);
        if (opt.callback && !opt.callback({it, z, alpha, seconds_since(t0)})) s.termination = Termination::kCancelled;
        if (before - z.z <= opt.relative_decrease * before && s.termination != Termination::kCancelled)
          s.termination = Termination::kStalled;
        break;
      }
      alpha *= 0.5;
    }
    // A full step says the model holds: trust it more; a halved one, less.
    lambda = alpha >= 1.0 ? std::max(lambda / 4, 1e-9) : std::min(lambda * 4 / alpha, 1e6);
    if (!accepted) {
      s.termination = Termination::kStepTooSmall;
      break;
    }
    if (s.termination == Termination::kCancelled || s.termination == Termination::kStalled) break;
  }
  s.final = z;
  s.seconds = seconds_since(t0);
  return s;
}

}  // namespace

std::optional<SolverKind> parse_solver(std::string_view name) {
  if (name == "none") return SolverKind::kNone;
  if (name == "descent") return SolverKind::kDescent;
  if (name == "lbfgsb") return SolverKind::kLbfgsb;
  if (name == "gauss-newton") return SolverKind::kGaussNewton;
  return std::nullopt;
}

std::string_view solver_name(SolverKind k) {
  switch (k) {
    case SolverKind::kNone:
      return "none";
    case SolverKind::kDescent:
      return "descent";
    case SolverKind::kLbfgsb:
      return "lbfgsb";
    case SolverKind::kGaussNewton:
      return "gauss-newton";
  }
  return "?";
}

std::string_view termination_name(Termination t) {
  switch (t) {
    case Termination::kStepTooSmall:
      return "step too small";
    case Termination::kStalled:
      return "stalled";
    case Termination::kMaxIterations:
      return "iteration limit";
    case Termination::kConverged:
      return "converged";
    case Termination::kLineSearchFailed:
      return "line search found no decrease";
    case Termination::kCancelled:
      return "cancelled";
    case Termination::kNothingToDo:
      return "nothing to do";
  }
  return "?";
}

bool SolverOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (max_iterations < 0)
    why << "max_iterations must be >= 0, got " << max_iterations;
  else if (!(min_step > 0 && min_step < 1))
    why << "min_step must lie in (0, 1), got " << min_step;
  else if (!(relative_decrease >= 0 && relative_decrease < 1))
    why << "relative_decrease must lie in [0, 1), got " << relative_decrease;
  else if (window < 1)
    why << "window must be >= 1, got " << window;
  else if (lbfgs_memory < 1 || lbfgs_memory > 100)
    why << "lbfgs_memory must lie in [1, 100], got " << lbfgs_memory;
  else if (lbfgs_subspace_iterations < 0 || lbfgs_subspace_iterations > 100)
    why << "lbfgs_subspace_iterations must lie in [0, 100], got " << lbfgs_subspace_iterations;
  else if (cg_max_iterations < 1)
    why << "cg_max_iterations must be >= 1, got " << cg_max_iterations;
  else if (!(cg_tolerance > 0 && cg_tolerance < 1))
    why << "cg_tolerance must lie in (0, 1), got " << cg_tolerance;
  else if (!(damping >= 0) || !std::isfinite(damping))
    why << "damping must be a finite number >= 0, got " << damping;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

std::string SolverSummary::brief() const {
  std::ostringstream o;
  o << solver << ": " << iterations << " iterations, " << evaluations << " evaluations, ";
  if (products > 0) o << products << " products, ";
  o << "Z " << initial.z << " -> " << final.z << ", " << termination_name(termination) << ", " << seconds << " s";
  return o.str();
}

SolverSummary minimise(Objective& obj, Eigen::VectorXd& d, Eigen::VectorXd& t, const Bounds& bounds,
                       const SolverOptions& opt) {
  project(d, t, bounds);
  obj.hold_means(d, t);
  if (opt.kind == SolverKind::kNone || obj.num_guns() == 0 || (!opt.move_distance && !opt.move_time)) {
    SolverSummary s;
    s.solver = std::string(solver_name(opt.kind));
    s.termination = Termination::kNothingToDo;
    s.initial = s.final = obj.evaluate(d, t);
    s.evaluations = 1;
    s.history.push_back(s.initial.z);
    return s;
  }
  switch (opt.kind) {
    case SolverKind::kDescent:
      return descent(obj, d, t, bounds, opt);
    case SolverKind::kGaussNewton:
      return gauss_newton(obj, d, t, bounds, opt);
    default:
      return lbfgsb(obj, d, t, bounds, opt);
  }
}

}  // namespace sprayplan
