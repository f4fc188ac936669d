#include "sprayplan/hierarchy.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>

#include "sprayplan/coating.h"
#include "sprayplan/neighbours.h"
#include "sprayplan/reach.h"
#include "sprayplan/statistics.h"
#include "sprayplan/stopwatch.h"

namespace sprayplan {

namespace {

/// Over the samples some gun reaches: the progress line must not show the unreachable 100 %.
double max_rel_error(const Eigen::VectorXd& a, const Eigen::VectorXd& s, const std::vector<std::uint8_t>& reach) {
  double m = 0;
  for (Index i = 0; i < a.size(); ++i)
    if ((static_cast<size_t>(i) >= reach.size() || reach[static_cast<size_t>(i)]) && s[i] > 0)
      m = std::max(m, std::abs(a[i] - s[i]) / s[i]);
  return m;
}

/// 1 for the samples that at least one pair reaches.
std::vector<std::uint8_t> reached(const PairSet& pairs, Index samples) {
  std::vector<std::uint8_t> r(static_cast<size_t>(samples), 0);
  for (Index i : pairs.samples) r[static_cast<size_t>(i)] = 1;
  return r;
}

Eigen::VectorXd mask_weights(const std::vector<std::uint8_t>& reach) {
  Eigen::VectorXd w(static_cast<Index>(reach.size()));
  for (size_t i = 0; i < reach.size(); ++i) w[static_cast<Index>(i)] = reach[i] ? 1.0 : 0.0;
  return w;
}
}  // namespace

bool HierarchyOptions::validate(std::string* error) const {
  std::ostringstream why;
  std::string inner;
  if (!(distance_min_mm > 0) || !std::isfinite(distance_min_mm))
    why << "distance_min_mm must be a positive number of mm, got " << distance_min_mm;
  else if (!(distance_max_mm >= distance_min_mm) || !std::isfinite(distance_max_mm))
    why << "distance_max_mm must be >= distance_min_mm (" << distance_min_mm << "), got " << distance_max_mm;
  else if (!objective.validate(&inner))
    why << "objective." << inner;
  else if (!solver.validate(&inner))
    why << "solver." << inner;
  else if (wls_rounds < 0 || wls_rounds > 20)
    why << "wls_rounds must lie in [0, 20], got " << wls_rounds;
  else if (!(reach_min_fraction >= 0 && reach_min_fraction < 1))
    why << "reach_min_fraction must lie in [0, 1), got " << reach_min_fraction;
  else if (!(wls_weight_min > 0 && wls_weight_min <= 1 && wls_weight_max >= 1))
    why << "wls weight clamp must satisfy 0 < min <= 1 <= max, got [" << wls_weight_min << ", " << wls_weight_max
        << "]";
  else if (correction_iterations < 0)
    why << "correction_iterations must be >= 0, got " << correction_iterations;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

WlsOutcome weighted_rounds(Objective& obj, Eigen::VectorXd& d, Eigen::VectorXd& t,
                           const std::vector<std::uint8_t>& interior, Eigen::VectorXd w, const SolverSummary& first,
                           int rounds, const HierarchyOptions& opt, const Bounds& bounds,
                           const std::function<bool(int, const IterationRecord&)>& report, const RoundJudge& judge) {
  const Eigen::VectorXd& S = obj.target();
  // The samples the caller weighs (its reach rule) that some pair reaches.
  std::vector<std::uint8_t> reach = reached(obj.pairs(), obj.num_samples());
  for (size_t i = 0; i < reach.size(); ++i) reach[i] = reach[i] && w[static_cast<Index>(i)] > 0;
  std::vector<std::uint8_t> inner = interior;
  for (size_t i = 0; i < inner.size(); ++i) inner[i] = inner[i] && reach[i];
  if (std::find(inner.begin(), inner.end(), 1) == inner.end()) inner = reach;
  WlsOutcome out;
  obj.set_weights(w);
  Eigen::VectorXd a = obj.thickness(d, t);
  auto interior_errors = [&](WlsRound& r) {
    r.judged_apart = static_cast<bool>(judge);
    const ErrorStats st = judge ? judge(d, t) : error_stats(relative_errors(a, S), inner);
    r.interior_mean_abs_rel_error = st.mean_abs_rel_error;
    r.interior_max_abs_rel_error = st.max_abs_rel_error;
  };
  WlsRound r0;
  r0.solve = first;
  interior_errors(r0);
  out.rounds.push_back(r0);
  Eigen::VectorXd best_d = d, best_t = t, best_w = w;
  double best_max = r0.interior_max_abs_rel_error;
  for (int round = 1; round <= rounds; ++round) {
    Eigen::VectorXd raw = (w.array() * (S - a).array().abs()).matrix();
    Index active = 0;
    double sum = 0;
    for (Index i = 0; i < raw.size(); ++i)
      if (reach[static_cast<size_t>(i)]) ++active, sum += raw[i];
    const double mean = active ? sum / active : 0.0;
    if (!(mean > 0)) break;  // already exact
    raw = raw.cwiseMax(opt.wls_weight_min * mean).cwiseMin(opt.wls_weight_max * mean);
    // Masked samples (target 0) keep their weight: their deposit is small by design, and
    // reweighting by it would loosen the mask round after round.
    for (Index i = 0; i < raw.size(); ++i)
      if (!(S[i] > 0)) raw[i] = w[i] > 0 ? mean : 0.0;
    for (Index i = 0; i < raw.size(); ++i)
      if (!reach[static_cast<size_t>(i)]) raw[i] = 0;
    w = raw * (static_cast<double>(active) / raw.sum());
    obj.set_weights(w);
    SolverOptions so = opt.solver;
    so.max_iterations = opt.wls_max_iterations;
    if (so.kind != opt.wls_solver) so.kind = opt.wls_solver, so.relative_decrease = opt.wls_relative_decrease;
    so.callback = [&](const IterationRecord& r) { return report ? report(round, r) : true; };
    WlsRound wr;
    wr.round = round;
    wr.solve = minimise(obj, d, t, bounds, so);
    a = obj.thickness(d, t);
    interior_errors(wr);
    out.rounds.push_back(wr);
    if (wr.interior_max_abs_rel_error < best_max) {
      best_max = wr.interior_max_abs_rel_error;
      best_d = d, best_t = t, best_w = w;
      out.kept_round = round;
    } else {
      break;  // "as long as an improvement can be noticed" (§5.2)
    }
  }
  d = best_d, t = best_t;
  obj.set_weights(best_w);
  out.weights = std::move(best_w);
  return out;
}

void transfer_level(const Points& from_base, const Eigen::VectorXd& from_d, const Eigen::VectorXd& from_t,
                    const Points& to_base, Eigen::VectorXd& to_d, Eigen::VectorXd& to_t, int k) {
  const Neighbourhood nb = nearest_of(from_base, to_base, k);
  const Index n = static_cast<Index>(to_base.rows());
  to_d.setZero(n);
  to_t.setZero(n);
  for (Index j = 0; j < n; ++j)
    for (int q = 0; q < k; ++q) {
      const size_t r = static_cast<size_t>(j) * k + q;
      if (nb.index[r] < 0) continue;
      to_d[j] += nb.weight[r] * from_d[nb.index[r]];
      to_t[j] += nb.weight[r] * from_t[nb.index[r]];
    }
}

HierarchyResult solve_hierarchy(const DepositionModel& model, const SampleData& samples,
                                const std::vector<GunLevel>& levels, const VisibilityFn& visibility,
                                const HierarchyOptions& opt, const ProgressFn& progress, const LevelStart* start,
                                const JudgeSet* judge) {
  HierarchyResult result;
  const int nlev = static_cast<int>(levels.size());
  const bool solving = opt.solver.kind != SolverKind::kNone;
  const int first = solving ? 0 : nlev - 1;
  const double d_mid = 0.5 * (opt.distance_min_mm + opt.distance_max_mm);
  Eigen::VectorXd d, t, prev_d, prev_t;
  const Points* prev_base = nullptr;
  const Eigen::VectorXd& S = samples.target_mm;
  const std::vector<std::uint8_t>& interior = samples.interior;

  for (int l = first; l < nlev; ++l) {
    const auto t0 = Clock::now();
    const GunLevel& level = levels[static_cast<size_t>(l)];
    const Index n = level.size();
    const bool coarse = l < nlev - 1 || opt.last_is_coarse;
    LevelReport rep;
    rep.level = l;
    rep.spacing_mm = level.spacing_mm;
    rep.guns = n;
    Bounds bounds{opt.distance_min_mm, opt.distance_max_mm, {}, {}, {}};
    if (level.interval.size() == n) bounds.d_lo = level.interval.lo_mm, bounds.d_hi = level.interval.hi_mm;
    Eigen::VectorXd t_interp;
    const bool transferred = prev_base || (start && l == first);
    if (prev_base) {
      transfer_level(*prev_base, prev_d, prev_t, level.base, d, t_interp);
      rep.transfer_scale = static_cast<double>(prev_base->rows()) / std::max<Index>(n, 1);
    } else if (transferred) {
      d = start->distance_mm;
      t_interp = start->time_s;
      rep.transfer_scale = start->scale;
    } else {
      d = Eigen::VectorXd::Constant(n, d_mid);
    }
    // The paper's start and the transferred distances, inside each gun's own interval.
    for (Index j = 0; j < n; ++j) d[j] = std::clamp(d[j], bounds.lo(j), bounds.hi(j));
    PairSet pairs = visibility(level, d, &rep.visibility);
    rep.pairs = pairs.size();
    std::vector<std::uint8_t> reach = reachable_samples(
        model, samples.position, samples.normal, level.base, level.direction, bounds.d_lo, bounds.d_hi, bounds.d_min,
        bounds.d_max, pairs, opt.reach_min_fraction * nominal_influence(model, d_mid));
    // A masked sample (target 0) weighs wherever any gun deposits on it: the rate rule is for
    // surface to be coated, not for surface to be spared.
    if (opt.reach_min_fraction > 0) {
      const std::vector<std::uint8_t> any = reached(pairs, static_cast<Index>(S.size()));
      for (Index i = 0; i < S.size(); ++i)
        if (!(S[i] > 0)) reach[static_cast<size_t>(i)] = any[static_cast<size_t>(i)];
    }
    // The objective keeps the level's one copy of its pairs.
    Objective obj(model, samples.position, samples.normal, S, level.base, level.direction, std::move(pairs),
                  opt.objective);
    if (samples.background_mm) obj.set_background(*samples.background_mm);
    if (samples.importance) obj.scale_importance(*samples.importance);
    rep.unreached_samples = static_cast<Index>(std::count(reach.begin(), reach.end(), 0));
    // Unreachable samples add a constant to Z_e that no gun can lower; left in, it would only
    // blunt the relative stopping test. They weigh nothing.
    const Eigen::VectorXd level_weights = mask_weights(reach);
    obj.set_weights(level_weights);

    auto report = [&](const std::string& phase, int round, const IterationRecord& r) {
      if (progress)
        progress({phase, l, nlev, round, r.iteration, r.terms.z, max_rel_error(obj.last_thickness(), S, reach)});
      return true;
    };
    if (!transferred) {
      rep.initial_time_s = obj.best_common_time(d);
      t = Eigen::VectorXd::Constant(n, rep.initial_time_s);
    } else {
      t = rep.transfer_scale * t_interp;
      obj.hold_means(d, t);
      const double c = obj.best_time_scale(d, t);
      rep.global_correction = c;
      t *= c;
      if (solving && opt.correction_iterations > 0) {
        SolverOptions corr = opt.solver;
        corr.move_distance = false;
        corr.max_iterations = opt.correction_iterations;
        corr.callback = [&](const IterationRecord& r) { return report("correction", 0, r); };
        Bounds cb = bounds;
        cb.t_max = t_interp;  // c_i ≤ 1
        rep.correction = minimise(obj, d, t, cb, corr);
      }
    }
    if (solving) {
      SolverOptions so = opt.solver;
      // A coarse level only starts the next: it need not be solved further than that can use.
      if (coarse && opt.coarse_max_iterations >= 0) so.max_iterations = opt.coarse_max_iterations;
      so.callback = [&](const IterationRecord& r) { return report("level", 0, r); };
      rep.solve = minimise(obj, d, t, bounds, so);
      // Truncated conjugate gradients leave the ill-conditioned part of a coarse level's Z (the
      // footprints' blur against the smoothness terms) half solved, and the transfer carries
      // that to the next level: L-BFGS-B, preconditioned by the same diagonal, finishes it.
      if (coarse && so.kind == SolverKind::kGaussNewton && opt.coarse_polish_iterations > 0) {
        SolverOptions p = so;
        p.kind = opt.wls_solver == SolverKind::kGaussNewton ? SolverKind::kLbfgsb : opt.wls_solver;
        p.relative_decrease = opt.wls_relative_decrease;
        p.max_iterations = opt.coarse_polish_iterations;
        p.callback = [&](const IterationRecord& r) { return report("polish", 0, r); };
        rep.polish = minimise(obj, d, t, bounds, p);
      }
    } else {
      obj.hold_means(d, t);
      rep.solve = minimise(obj, d, t, bounds, opt.solver);
    }

    if (l == nlev - 1) {
      const int rounds = solving ? opt.wls_rounds : 0;
      RoundJudge judge_round;
      PairsBySample jby;
      std::int64_t judge_evaluations = 0;
      std::vector<std::uint8_t> judged;
      if (judge && rounds > 0) {
        // Pairs over each gun's whole interval (as the samples'), so they hold for every round.
        // The judge only needs the thickness, a few times: its pairs by sample (4 bytes each)
        // and the exact influence, not an Objective's kernel (24 to 40 bytes a pair). With
        // 2.25 times the samples' pairs it had set the whole run's peak memory.
        jby = transpose(judge->visibility(level, d, nullptr), static_cast<Index>(judge->position.rows()));
        const std::vector<std::uint8_t> jreach = reachable_samples(
            model, judge->position, judge->normal, level.base, level.direction, bounds.d_lo, bounds.d_hi, bounds.d_min,
            bounds.d_max, jby, opt.reach_min_fraction * nominal_influence(model, d_mid));
        judged.resize(jreach.size());
        for (size_t i = 0; i < judged.size(); ++i)
          judged[i] = jreach[i] && judge->interior[i] && judge->target_mm[static_cast<Index>(i)] > 0;
        if (std::find(judged.begin(), judged.end(), 1) != judged.end()) {
          judge_round = [&](const Eigen::VectorXd& dd, const Eigen::VectorXd& tt) {
            judge_evaluations += static_cast<std::int64_t>(jby.gun.size());
            const GunState guns{level.base, level.direction, dd, tt};
            return error_stats(
                relative_errors(simulate_thickness(model, judge->position, judge->normal, guns, jby), judge->target_mm),
                judged);
          };
        }
      }
      WlsOutcome w = weighted_rounds(
          obj, d, t, interior, level_weights, rep.solve, rounds, opt, bounds,
          [&](int round, const IterationRecord& r) { return report("wls", round, r); }, judge_round);
      result.pair_evaluations += judge_evaluations;
      result.wls = std::move(w.rounds);
      result.kept_round = w.kept_round;
      result.weights = std::move(w.weights);
    }
    result.pair_evaluations += obj.pair_evaluations();
    result.jacobian_pair_passes += obj.jacobian_pair_passes();
    rep.seconds = seconds_since(t0);
    result.levels.push_back(rep);
    prev_base = &level.base;
    prev_d = d;
    prev_t = t;
  }
  const GunLevel& finest = levels.back();
  result.guns = GunState{finest.base, finest.direction, d, t, finest.interval};
  return result;
}

}  // namespace sprayplan
