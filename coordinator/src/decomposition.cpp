#include "sprayplan/dist/decomposition.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "sprayplan/coating.h"
#include "sprayplan/objective.h"
#include "sprayplan/partition.h"
#include "sprayplan/solver.h"

namespace sprayplan::dist {

namespace {

void notice(const ProgressFn& progress, const std::string& phase) {
  if (progress) progress({phase, 0, 0, 0, 0, 0, 0});
}

}  // namespace

VisibilityOptions visibility_options(const PlanOptions& o) {
  VisibilityOptions vis;
  vis.distance_min_mm = o.distance_min_mm;
  vis.distance_max_mm = o.distance_max_mm;
  vis.opening_angle_deg = o.deposition.opening_angle_deg;
  return vis;
}

Overlap grow_overlap(const PairSet& pairs, const PairsBySample& seen_by, std::vector<std::uint8_t> s_prev,
                     std::vector<std::uint8_t> g_prev, int hops) {
  const Index m = static_cast<Index>(s_prev.size()), n = static_cast<Index>(g_prev.size());
  Overlap o;
  o.core_samples = s_prev;
  for (int hop = 1; hop <= hops; ++hop) {
    std::vector<std::uint8_t> s_next = s_prev, g_next = g_prev;
    for (Index i = 0; i < m; ++i)
      if (s_prev[i])
        for (std::int64_t k = seen_by.offsets[i]; k < seen_by.offsets[i + 1]; ++k) g_next[seen_by.gun[k]] = 1;
    for (Index j = 0; j < n; ++j)
      if (g_prev[j])
        for (std::int64_t k = pairs.offsets[j]; k < pairs.offsets[j + 1]; ++k) s_next[pairs.samples[k]] = 1;
    if (hop == hops) o.core_samples = s_prev;
    s_prev.swap(s_next);
    g_prev.swap(g_next);
  }
  o.samples = std::move(s_prev);
  o.guns = std::move(g_prev);
  return o;
}

Decomposition decompose(PlanSetup& setup, const SampleIndex& index, const PlanOptions& o, int np, int overlap,
                        const ProgressFn& progress) {
  PlanResult& r = setup.result;
  const std::vector<GunLevel>& levels = setup.levels;
  const GunLevel& finest = levels.back();
  const EvaluatedPoints& samples = r.samples;
  const Index m = samples.points.size(), n = finest.size();
  const int nlev = static_cast<int>(levels.size());
  Decomposition dec;

  const double d_mid = 0.5 * (o.distance_min_mm + o.distance_max_mm);
  const VisibilityOptions vis = visibility_options(o);
  std::vector<PairsBySample> seen_by(static_cast<size_t>(nlev));
  PairSet finest_pairs;
  for (int l = nlev >= 2 ? 1 : 0; l < nlev; ++l) {
    const Eigen::VectorXd d = clamp_to(levels[l].interval, Eigen::VectorXd::Constant(levels[l].size(), d_mid));
    PairSet p = compute_visibility(index, levels[l].base, levels[l].direction, d, vis, *setup.backend, nullptr,
                                   levels[l].interval);
    seen_by[l] = transpose(p, m);
    if (l == nlev - 1) finest_pairs = std::move(p);
  }
  // The coarsest level is solved here, globally: it is cheap (a quarter of the finest guns at
  // three levels), it gives every patch the same start, and its transfer to the finest level is
  // the estimate of what guns outside a patch deposit on its halo. The workers solve the finer
  // levels. With one level the patches start from the paper's initialisation and the background
  // is the initial cover.
  ObjectiveOptions oo;
  oo.cd = o.cd;
  oo.ct = o.ct;
  oo.neighbour_max_angle_deg = o.neighbour_angle_deg;
  const int patch_first = nlev >= 2 ? 1 : 0;
  Eigen::VectorXd bg_d = clamp_to(finest.interval, Eigen::VectorXd::Constant(n, d_mid)), bg_t;
  Eigen::VectorXd start_d, start_t;
  double start_scale = 1;
  Objective finest_objective(*r.model, samples.points.position, samples.points.normal, samples.target_mm, finest.base,
                             finest.direction, finest_pairs, oo);
  if (patch_first == 1) {
    notice(progress, "coarse level");
    HierarchyOptions h = o.hierarchy();
    h.wls_rounds = 0;
    h.last_is_coarse = true;  // as the local run solves it
    const VisibilityFn visibility = [&](const GunLevel& level, const Eigen::VectorXd& d, VisibilitySummary* sum) {
      return compute_visibility(index, level.base, level.direction, d, vis, *setup.backend, sum, level.interval);
    };
    const HierarchyResult coarse = solve_hierarchy(
        *r.model, {samples.points.position, samples.points.normal, samples.target_mm, samples.interior, nullptr},
        {levels[0]}, visibility, h, progress);
    dec.coarse_solved = true;
    dec.coarse = coarse.levels.front();
    transfer_level(levels[0].base, coarse.guns.distance_mm, coarse.guns.time_s, levels[1].base, start_d, start_t);
    start_scale = static_cast<double>(levels[0].size()) / levels[1].size();
    Eigen::VectorXd t_interp;
    transfer_level(levels[0].base, coarse.guns.distance_mm, coarse.guns.time_s, finest.base, bg_d, t_interp);
    bg_d = clamp_to(finest.interval, bg_d);
    bg_t = (static_cast<double>(levels[0].size()) / n) * t_interp;
    finest_objective.hold_means(bg_d, bg_t);
    bg_t *= finest_objective.best_time_scale(bg_d, bg_t);
  } else {
    bg_t = Eigen::VectorXd::Constant(n, finest_objective.best_common_time(bg_d));
  }
  const Points g0 = gun_positions(finest.base, finest.direction, bg_d);

  // Balance the patches' work, not just their area: a gun's solve work is its visible pairs
  // (walls, fillets and the strip have more per mm² than a flat top).
  PartitionOptions po;
  po.parts = np;
  po.face_work = Eigen::VectorXd::Zero(r.mesh.num_faces());
  for (Index j = 0; j < n; ++j)
    po.face_work[finest.workpiece_face[j]] +=
        static_cast<double>(finest_pairs.offsets[j + 1] - finest_pairs.offsets[j]);
  const std::vector<Index> part = partition_faces(r.mesh, r.topology, po, &dec.partition);
  dec.sample_owner.resize(static_cast<size_t>(m));
  for (Index i = 0; i < m; ++i) dec.sample_owner[i] = part[samples.points.face[i]];
  std::vector<std::vector<Index>> gun_owner(static_cast<size_t>(nlev));
  for (int l = 0; l < nlev; ++l) {
    gun_owner[l].resize(static_cast<size_t>(levels[l].size()));
    for (Index j = 0; j < levels[l].size(); ++j) gun_owner[l][j] = part[levels[l].workpiece_face[j]];
  }

  dec.tasks.resize(static_cast<size_t>(np));
  dec.patch.resize(static_cast<size_t>(np));
  for (int p = 0; p < np; ++p) {
    PatchTask& task = dec.tasks[p];
    PatchReport& rep = dec.patch[p];
    rep.patch_id = p;
    rep.area_mm2 = dec.partition.area_mm2[p];
    task.patch_id = p;
    std::vector<Index> owned_samples;
    std::vector<std::uint8_t> own_s(static_cast<size_t>(m), 0), own_g(static_cast<size_t>(n), 0);
    for (Index i = 0; i < m; ++i)
      if (dec.sample_owner[i] == p) owned_samples.push_back(i), own_s[i] = 1;
    for (Index j = 0; j < n; ++j) own_g[j] = gun_owner.back()[j] == p;
    const Overlap ov = grow_overlap(finest_pairs, seen_by.back(), std::move(own_s), std::move(own_g), overlap);
    // Guns of each level: the patch's own, then those that see its samples (the finest level:
    // the overlap's guns; coarser ones: those that see the core samples).
    std::vector<std::vector<std::uint8_t>> in_problem(static_cast<size_t>(nlev));
    task.levels.resize(static_cast<size_t>(nlev - patch_first));
    for (int l = patch_first; l < nlev; ++l) {
      const Index nl = levels[l].size();
      std::vector<std::uint8_t>& use = in_problem[l];
      use.assign(static_cast<size_t>(nl), 0);
      std::vector<Index> own, halo;
      for (Index j = 0; j < nl; ++j)
        if (gun_owner[l][j] == p) own.push_back(j), use[j] = 1;
      if (l == nlev - 1) {
        for (Index j = 0; j < nl; ++j)
          if (ov.guns[j] && !use[j]) use[j] = 2, halo.push_back(j);
      } else {
        for (Index i = 0; i < m; ++i)
          if (ov.core_samples[i])
            for (std::int64_t k = seen_by[l].offsets[i]; k < seen_by[l].offsets[i + 1]; ++k) {
              const Index j = seen_by[l].gun[k];
              if (!use[j]) use[j] = 2, halo.push_back(j);
            }
      }
      std::sort(halo.begin(), halo.end());
      PatchTask::Level& tl = task.levels[static_cast<size_t>(l - patch_first)];
      tl.spacing_mm = levels[l].spacing_mm;
      tl.owned_guns = static_cast<Index>(own.size());
      tl.gun_ids = own;
      tl.gun_ids.insert(tl.gun_ids.end(), halo.begin(), halo.end());
      const Index k = static_cast<Index>(tl.gun_ids.size());
      tl.base.resize(k, 3);
      tl.direction.resize(k, 3);
      tl.on_strip.resize(static_cast<size_t>(k));
      tl.distance_lo_mm.resize(k);
      tl.distance_hi_mm.resize(k);
      const bool own_interval = levels[l].interval.size() == nl;
      for (Index q = 0; q < k; ++q) {
        const Index j = tl.gun_ids[q];
        tl.base.row(q) = levels[l].base.row(j);
        tl.direction.row(q) = levels[l].direction.row(j);
        tl.on_strip[q] = levels[l].on_strip[j];
        tl.distance_lo_mm[q] = own_interval ? levels[l].interval.lo_mm[j] : o.distance_min_mm;
        tl.distance_hi_mm[q] = own_interval ? levels[l].interval.hi_mm[j] : o.distance_max_mm;
      }
      if (l == nlev - 1) {
        rep.owned_guns = tl.owned_guns;
        rep.halo_guns = k - tl.owned_guns;
      }
      if (l == patch_first && patch_first > 0) {
        task.start_distance_mm.resize(k);
        task.start_time_s.resize(k);
        for (Index q = 0; q < k; ++q) {
          task.start_distance_mm[q] = start_d[tl.gun_ids[q]];
          task.start_time_s[q] = start_t[tl.gun_ids[q]];
        }
        task.start_scale = start_scale;
      }
    }
    // Samples: the patch's own, then the overlap's.
    std::vector<Index> halo_samples;
    for (Index i = 0; i < m; ++i)
      if (ov.samples[i] && dec.sample_owner[i] != p) halo_samples.push_back(i);
    task.owned_samples = static_cast<Index>(owned_samples.size());
    task.sample_ids = owned_samples;
    task.sample_ids.insert(task.sample_ids.end(), halo_samples.begin(), halo_samples.end());
    const Index ks = static_cast<Index>(task.sample_ids.size());
    task.sample_position.resize(ks, 3);
    task.sample_normal.resize(ks, 3);
    task.target_mm.resize(ks);
    task.background_mm.setZero(ks);
    task.interior.resize(static_cast<size_t>(ks));
    const std::vector<std::uint8_t>& finest_use = in_problem.back();
    const Points axes = -finest.direction;
    for (Index q = 0; q < ks; ++q) {
      const Index i = task.sample_ids[q];
      task.sample_position.row(q) = samples.points.position.row(i);
      task.sample_normal.row(q) = samples.points.normal.row(i);
      task.target_mm[q] = samples.target_mm[i];
      task.interior[q] = samples.interior[i];
      // The background: the deposit of the finest guns outside the patch's problem, held at the
      // coarse solve's transfer (or the initial cover).
      double b = 0;
      for (std::int64_t k = seen_by.back().offsets[i]; k < seen_by.back().offsets[i + 1]; ++k) {
        const Index j = seen_by.back().gun[k];
        if (finest_use[j]) continue;
        b += bg_t[j] * r.model->influence(samples.points.position.row(i).data(), samples.points.normal.row(i).data(),
                                          g0.row(j).data(), axes.row(j).data());
      }
      task.background_mm[q] = r.model->flow_rate() * b;
    }
    rep.owned_samples = task.owned_samples;
    rep.halo_samples = ks - task.owned_samples;
  }
  return dec;
}

Stitched stitch(const std::vector<PatchResult>& results, Index guns, Index samples) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Stitched s;
  s.distance_mm = Eigen::VectorXd::Constant(guns, nan);
  s.time_s = Eigen::VectorXd::Constant(guns, nan);
  s.weight = Eigen::VectorXd::Constant(samples, nan);
  s.gun_owner.assign(static_cast<size_t>(guns), -1);
  for (const PatchResult& pr : results) {
    for (size_t q = 0; q < pr.gun_ids.size(); ++q) {
      s.gun_owner[static_cast<size_t>(pr.gun_ids[q])] = pr.patch_id;
      s.distance_mm[pr.gun_ids[q]] = pr.distance_mm[static_cast<Index>(q)];
      s.time_s[pr.gun_ids[q]] = pr.time_s[static_cast<Index>(q)];
    }
    for (size_t q = 0; q < pr.sample_ids.size(); ++q) s.weight[pr.sample_ids[q]] = pr.weight[static_cast<Index>(q)];
  }
  for (Index j = 0; j < guns; ++j) s.guns_missing += std::isnan(s.time_s[j]);
  for (Index i = 0; i < samples; ++i) s.samples_missing += std::isnan(s.weight[i]);
  return s;
}

SeamBand seam_band(const PairSet& pairs, const PairsBySample& by_sample, const std::vector<Index>& gun_owner,
                   int hops) {
  const Index n = pairs.num_guns();
  const Index m = static_cast<Index>(by_sample.offsets.size()) - 1;
  std::vector<std::uint8_t> free_gun(static_cast<size_t>(n), 0), in_band(static_cast<size_t>(m), 0);
  for (Index i = 0; i < m; ++i) {
    const std::int64_t a = by_sample.offsets[i], b = by_sample.offsets[i + 1];
    bool mixed = false;
    for (std::int64_t k = a + 1; k < b && !mixed; ++k)
      mixed = gun_owner[static_cast<size_t>(by_sample.gun[k])] != gun_owner[static_cast<size_t>(by_sample.gun[a])];
    if (mixed)
      for (std::int64_t k = a; k < b; ++k) free_gun[static_cast<size_t>(by_sample.gun[k])] = 1;
  }
  for (int hop = 1; hop < hops; ++hop) {
    std::vector<std::uint8_t> seen(static_cast<size_t>(m), 0);
    for (Index j = 0; j < n; ++j)
      if (free_gun[static_cast<size_t>(j)])
        for (std::int64_t k = pairs.offsets[j]; k < pairs.offsets[j + 1]; ++k)
          seen[static_cast<size_t>(pairs.samples[k])] = 1;
    for (Index i = 0; i < m; ++i)
      if (seen[static_cast<size_t>(i)])
        for (std::int64_t k = by_sample.offsets[i]; k < by_sample.offsets[i + 1]; ++k)
          free_gun[static_cast<size_t>(by_sample.gun[k])] = 1;
  }
  SeamBand band;
  for (Index j = 0; j < n; ++j) {
    if (!free_gun[static_cast<size_t>(j)]) continue;
    band.guns.push_back(j);
    for (std::int64_t k = pairs.offsets[j]; k < pairs.offsets[j + 1]; ++k)
      in_band[static_cast<size_t>(pairs.samples[k])] = 1;
  }
  std::vector<Index> local(static_cast<size_t>(m), -1);
  for (Index i = 0; i < m; ++i)
    if (in_band[static_cast<size_t>(i)]) {
      local[static_cast<size_t>(i)] = static_cast<Index>(band.samples.size());
      band.samples.push_back(i);
    }
  band.pairs.offsets.reserve(band.guns.size() + 1);
  for (const Index j : band.guns) {
    for (std::int64_t k = pairs.offsets[j]; k < pairs.offsets[j + 1]; ++k)
      band.pairs.samples.push_back(local[static_cast<size_t>(pairs.samples[k])]);
    band.pairs.offsets.push_back(static_cast<std::int64_t>(band.pairs.samples.size()));
  }
  return band;
}

Reconciliation reconcile(PlanSetup& setup, const SampleIndex& index, const Stitched& st, const PlanOptions& o,
                         Eigen::VectorXd& d, Eigen::VectorXd& t, const ProgressFn& progress) {
  const PlanResult& r = setup.result;
  const GunLevel& finest = setup.levels.back();
  const Index m = r.samples.points.size(), n = finest.size();
  const int nlev = static_cast<int>(setup.levels.size());
  const DistributionOptions& cut = o.distribution;
  const Eigen::VectorXd& w = st.weight;
  Reconciliation out;
  const VisibilityOptions vis = visibility_options(o);
  const HierarchyOptions gh = o.hierarchy();
  LevelReport& global = out.level;
  global.level = nlev - 1;
  global.spacing_mm = finest.spacing_mm;
  global.guns = n;
  {
    const PairSet pairs = compute_visibility(index, finest.base, finest.direction, d, vis, *setup.backend,
                                             &global.visibility, finest.interval);
    // The descent's problem: every gun, or the seam band's with the others' deposit fixed.
    std::vector<Index> free_guns, band_samples;
    PairSet band_pairs;
    Eigen::VectorXd background;
    const bool seam = cut.reconcile == "seam";
    if (seam) {
      const PairsBySample by_sample = transpose(pairs, m);
      SeamBand band = seam_band(pairs, by_sample, st.gun_owner, 2);
      Eigen::VectorXd fixed_t = t;
      for (const Index j : band.guns) fixed_t[j] = 0;
      const Eigen::VectorXd fixed =
          simulate_thickness(*r.model, r.samples.points.position, r.samples.points.normal,
                             GunState{finest.base, finest.direction, d, fixed_t, finest.interval}, by_sample);
      background.resize(static_cast<Index>(band.samples.size()));
      for (size_t k = 0; k < band.samples.size(); ++k) background[static_cast<Index>(k)] = fixed[band.samples[k]];
      free_guns = std::move(band.guns);
      band_samples = std::move(band.samples);
      band_pairs = std::move(band.pairs);
    } else {
      free_guns.resize(static_cast<size_t>(n));
      std::iota(free_guns.begin(), free_guns.end(), 0);
      band_samples.resize(static_cast<size_t>(m));
      std::iota(band_samples.begin(), band_samples.end(), 0);
    }
    const PairSet& free_pairs = seam ? band_pairs : pairs;
    const auto rows = [](const auto& all, const std::vector<Index>& ids) {
      std::decay_t<decltype(all)> part(static_cast<Index>(ids.size()), all.cols());
      for (size_t k = 0; k < ids.size(); ++k) part.row(static_cast<Index>(k)) = all.row(ids[k]);
      return part;
    };
    global.guns = static_cast<Index>(free_guns.size());
    global.pairs = free_pairs.size();
    out.free_guns = global.guns;
    out.samples = static_cast<Index>(band_samples.size());
    Objective obj(*r.model, rows(r.samples.points.position, band_samples), rows(r.samples.points.normal, band_samples),
                  rows(r.samples.target_mm, band_samples), rows(finest.base, free_guns),
                  rows(finest.direction, free_guns), free_pairs, gh.objective);
    obj.set_weights(rows(w, band_samples) / w.mean());
    if (background.size() > 0) obj.set_background(background);
    // The reconciliation is a few iterations from a good start: the rounds' minimiser (L-BFGS-B
    // after Gauss–Newton levels), whose iteration costs one evaluation.
    SolverOptions so = gh.solver;
    if (so.kind != gh.wls_solver) so.kind = gh.wls_solver, so.relative_decrease = gh.wls_relative_decrease;
    so.max_iterations = cut.global_iterations;
    so.callback = [&](const IterationRecord& rec) {
      if (progress) progress({"global descent", nlev - 1, nlev, 0, rec.iteration, rec.terms.z, 0});
      return true;
    };
    Eigen::VectorXd fd = rows(d, free_guns), ft = rows(t, free_guns);
    Bounds bounds{o.distance_min_mm, o.distance_max_mm, {}, {}, {}};
    if (finest.interval.size() == n)
      bounds.d_lo = rows(finest.interval.lo_mm, free_guns), bounds.d_hi = rows(finest.interval.hi_mm, free_guns);
    global.solve = minimise(obj, fd, ft, bounds, so);
    // The patches' weights came from patch-local residuals; rounds on the whole band (as the
    // local run ends) reweight the samples along the borders too.
    if (cut.global_wls_rounds > 0) {
      HierarchyOptions h = gh;
      h.wls_max_iterations = cut.global_iterations;
      std::vector<std::uint8_t> interior(band_samples.size());
      for (size_t k = 0; k < band_samples.size(); ++k) interior[k] = r.samples.interior[band_samples[k]];
      const WlsOutcome wls =
          weighted_rounds(obj, fd, ft, interior, obj.weights(), global.solve, cut.global_wls_rounds, h, bounds,
                          [&](int round, const IterationRecord& rec) {
                            if (progress)
                              progress({"global wls", nlev - 1, nlev, round, rec.iteration, rec.terms.z, 0});
                            return true;
                          });
      out.wls = wls;
    }
    for (size_t k = 0; k < free_guns.size(); ++k) {
      d[free_guns[k]] = fd[static_cast<Index>(k)];
      t[free_guns[k]] = ft[static_cast<Index>(k)];
    }
  }
  return out;
}

namespace {

// FNV-1a over 64-bit words (bytes at the tail): fast enough to hash a job's tens of MB in a few
// tens of ms, and every bit of the content moves the result.
class Hasher {
 public:
  void bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    std::size_t i = 0;
    for (; i + 8 <= size; i += 8) {
      std::uint64_t w;
      std::memcpy(&w, p + i, 8);
      mix(w);
    }
    for (; i < size; ++i) mix(p[i]);
    mix(size);  // lengths too: [a][bc] and [ab][c] differ
  }
  template <class T>
  void value(const T& v) {
    bytes(&v, sizeof v);
  }
  void text(const std::string& s) { bytes(s.data(), s.size()); }
  template <class T>
  void vec(const std::vector<T>& v) {
    bytes(v.data(), v.size() * sizeof(T));
  }
  template <class D>
  void mat(const Eigen::PlainObjectBase<D>& m) {
    value(m.rows());
    value(m.cols());
    bytes(m.data(), static_cast<std::size_t>(m.size()) * sizeof(typename D::Scalar));
  }
  std::uint64_t result() const {
    std::uint64_t h = h_;  // a final avalanche so that nearby inputs land far apart
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdULL;
    h ^= h >> 33;
    return h;
  }

 private:
  void mix(std::uint64_t w) {
    h_ ^= w;
    h_ *= 0x100000001b3ULL;
  }
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

}  // namespace

std::uint64_t content_hash(const JobDescription& job, const std::vector<PatchTask>& tasks) {
  Hasher h;
  h.value(job.protocol_version);
  h.mat(job.workpiece.vertices);
  h.mat(job.workpiece.faces);
  const SolveSettings& s = job.settings;
  h.text(s.options_json);
  h.vec(s.profile_h_per_sr);
  h.vec(s.efficiency_zeta);
  h.value(job.patches);
  for (const PatchTask& t : tasks) {
    h.value(t.patch_id);
    h.vec(t.sample_ids);
    h.mat(t.sample_position);
    h.mat(t.sample_normal);
    h.mat(t.target_mm);
    h.mat(t.background_mm);
    h.vec(t.interior);
    h.value(t.owned_samples);
    for (const PatchTask::Level& l : t.levels) {
      h.value(l.spacing_mm);
      h.vec(l.gun_ids);
      h.mat(l.base);
      h.mat(l.direction);
      h.vec(l.on_strip);
      h.mat(l.distance_lo_mm);
      h.mat(l.distance_hi_mm);
      h.value(l.owned_guns);
    }
    h.mat(t.start_distance_mm);
    h.mat(t.start_time_s);
    h.value(t.start_scale);
  }
  return h.result();
}

std::string wire_job_id(const std::string& job_id, std::uint64_t hash) {
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return job_id + "~" + hex;
}

}  // namespace sprayplan::dist
