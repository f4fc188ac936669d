#pragma once
// EGL visibility against Embree on parts where rasterising goes wrong most easily (thin ribs,
// double walls, lips, concave corners, a U-channel), with samples and admissible guns made as
// the planner makes them. Shared by tests/test_visibility_agreement.cpp (coarse, asserted) and
// bench/bench_visibility_agreement.cpp (the paper's densities, printed).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "sprayplan/coating.h"
#include "sprayplan/planner.h"
#include "sprayplan/segment_triangle.h"
#include "sprayplan/shapes.h"
#include "sprayplan/visibility.h"
#include "sprayplan/visibility_egl.h"
#include "test_meshes.h"

namespace sprayplan::test {

struct AgreementPart {
  std::string name;
  Mesh mesh;
};

/// The parts, each meshed with edges of about `edge` mm:
/// - rib-lip: `sprayplan generate rib-lip`, a plate with a 2 mm thin rib and a 2 mm lip 25 mm
///   above it (the part);
/// - double-wall: a plate with a second sheet 2 mm above its half (a doubler), both open and
///   coated from above: the gap is seen only past the upper sheet's edge or through its back;
/// - concave-corner: `sprayplan generate hat` with 0.5 mm fillets, four nearly sharp corners
///   of 85° and 95°;
/// - block: a closed box standing on a plate, unwelded: a foreign concave corner all round its
///   foot, and a solid whose back faces the renderer culls;
/// - u-channel: 30 mm wide, 60 mm deep, coated inside.
inline std::vector<AgreementPart> agreement_parts(double edge) {
  std::vector<AgreementPart> parts;
  ShapeOptions so;
  so.edge_length_mm = edge;
  parts.push_back({"rib-lip", generate_shape(Shape::kRibLip, so)});
  Mesh doubler = grid_plane(100, 160, edge);
  for (Index v = 0; v < doubler.num_vertices(); ++v) doubler.vertices(v, 0) += 50, doubler.vertices(v, 2) = 2;
  parts.push_back({"double-wall", joined(grid_plane(200, 160, edge), doubler)});
  ShapeOptions hat = so;
  hat.fillet_radius_mm = 0.5;
  parts.push_back({"concave-corner", generate_shape(Shape::kHat, hat)});
  parts.push_back({"block", joined(grid_plane(160, 160, edge), welded(box({-20, -20, 0}, {20, 20, 30}, edge)))});
  parts.push_back({"u-channel", u_channel(30, 60, 160, edge)});
  return parts;
}

/// Samples and admissible guns on a part, as `sprayplan plan` makes them (orientation, the
/// boundary strip, crease guns, admissible intervals); each gun at a random distance within its
/// own interval, so the views vary in width and depth as they do during a descent.
struct AgreementScene {
  std::string name;
  Mesh mesh;  // as the planner holds it
  SurfacePoints samples;
  Points base, dir;
  Eigen::VectorXd d;
};

inline AgreementScene agreement_scene(const AgreementPart& part, double sample_spacing, double gun_spacing,
                                      int turk_iterations, std::uint64_t seed = 5) {
  PlanOptions o;
  o.sample_spacing_mm = sample_spacing;
  o.gun_spacing_mm = gun_spacing;
  o.levels = 1;
  o.solver = SolverKind::kNone;
  o.turk_iterations = turk_iterations;
  o.seed = seed;
  PlanSetup setup = prepare_plan(part.mesh, o);
  const GunLevel& guns = setup.levels.back();
  AgreementScene s{part.name, setup.result.mesh, setup.result.samples.points, guns.base, guns.direction, {}};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  s.d.resize(guns.size());
  for (Index j = 0; j < guns.size(); ++j) {
    const double lo = guns.interval.empty() ? o.distance_min_mm : guns.interval.lo_mm[j];
    const double hi = guns.interval.empty() ? o.distance_max_mm : guns.interval.hi_mm[j];
    s.d[j] = lo + unit(rng) * (hi - lo);
  }
  return s;
}

struct Agreement {
  std::int64_t candidates = 0, embree_visible = 0, egl_visible = 0;
  std::int64_t embree_only = 0, egl_only = 0;  // visible for one backend only
  std::int64_t oracle_with_egl = 0;            // disagreements where the exact test sides with EGL
  double pair_agreement = 1, occluded_agreement = 1, thickness_agreement = 1, worst_thickness = 0;
  Index guns = 0, samples = 0;
  double embree_seconds = 0, egl_seconds = 0;
  EglStats stats;
  std::int64_t embree_occluded() const { return candidates - embree_visible; }
};

/// The pairs of a that b lacks, gun by gun (both sorted by sample within a gun).
inline std::vector<std::pair<Index, Index>> pairs_missing(const PairSet& a, const PairSet& b) {
  std::vector<std::pair<Index, Index>> out;
  std::vector<Index> diff;
  for (Index j = 0; j < a.num_guns(); ++j) {
    diff.clear();
    std::set_difference(a.samples.begin() + a.offsets[j], a.samples.begin() + a.offsets[j + 1],
                        b.samples.begin() + b.offsets[j], b.samples.begin() + b.offsets[j + 1],
                        std::back_inserter(diff));
    for (Index i : diff) out.emplace_back(j, i);
  }
  return out;
}

/// SPEC §2 by brute force in double precision: the referee for the pairs the backends disagree on.
inline bool exactly_visible(const Mesh& mesh, const Eigen::Vector3d& g, const Eigen::Vector3d& s, double tol) {
  const double len = (s - g).norm();
  if (!(len > tol)) return true;
  const Eigen::Vector3d dir = (s - g) / len;
  for (Index f = 0; f < mesh.num_faces(); ++f)
    if (ray_triangle_distance(g, dir, mesh.corner(f, 0), mesh.corner(f, 1), mesh.corner(f, 2)) < len - tol)
      return false;
  return true;
}

inline Agreement compare_backends(const AgreementScene& s, OcclusionBackend& egl) {
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  auto embree = make_embree_backend(s.mesh);
  VisibilitySummary se, sg;
  const PairSet pe = compute_visibility(index, s.base, s.dir, s.d, opt, *embree, &se);
  const PairSet pg = compute_visibility(index, s.base, s.dir, s.d, opt, egl, &sg);
  Agreement a;
  a.guns = static_cast<Index>(s.base.rows());
  a.samples = s.samples.size();
  a.candidates = se.candidates;
  a.embree_visible = se.visible;
  a.egl_visible = sg.visible;
  a.embree_seconds = se.occlusion_seconds;
  a.egl_seconds = sg.occlusion_seconds;
  a.stats = egl_last_stats(egl);
  const auto only_embree = pairs_missing(pe, pg), only_egl = pairs_missing(pg, pe);
  a.embree_only = static_cast<std::int64_t>(only_embree.size());
  a.egl_only = static_cast<std::int64_t>(only_egl.size());
  const Points g = gun_positions(s.base, s.dir, s.d);
  for (const bool egl_sees : {false, true})
    for (const auto& [j, i] : egl_sees ? only_egl : only_embree)
      a.oracle_with_egl += exactly_visible(s.mesh, g.row(j).transpose(), s.samples.position.row(i).transpose(),
                                           opt.hit_tolerance_mm) == egl_sees;
  if (a.candidates > 0) a.pair_agreement = 1 - double(a.embree_only + a.egl_only) / double(a.candidates);
  if (a.embree_occluded() > 0) a.occluded_agreement = 1 - double(a.egl_only) / double(a.embree_occluded());

  // Thickness from either pair set, every gun spraying 0.4 s (about the paper's mean time).
  const GunState guns{s.base, s.dir, s.d, Eigen::VectorXd::Constant(a.guns, 0.4)};
  const DepositionModel model;
  const Eigen::VectorXd te = simulate_thickness(model, s.samples.position, s.samples.normal, guns, pe);
  const Eigen::VectorXd tg = simulate_thickness(model, s.samples.position, s.samples.normal, guns, pg);
  Index close = 0;
  for (Index i = 0; i < te.size(); ++i) {
    const double rel = te[i] > 0 ? std::abs(tg[i] - te[i]) / te[i] : (tg[i] > 0 ? 1.0 : 0.0);
    close += rel <= 0.01;
    a.worst_thickness = std::max(a.worst_thickness, rel);
  }
  a.thickness_agreement = te.size() ? double(close) / double(te.size()) : 1;
  return a;
}

inline void print_agreement(const Agreement& a, const std::string& label) {
  std::printf(
      "[ agree    ] %-16s %6d guns %6d samples %8lld candidates, Embree occludes %7lld; disagree %lld (%lld only "
      "Embree-visible, %lld only EGL-visible; the exact test sides with EGL in %lld): pairs %.4f %%, occluded %.4f %%, "
      "thickness within 1 %% at %.3f %% (worst %.2f %%); %.0f triangles and %.0f slivers a view, %lld pairs refined "
      "(%.2f "
      "%%), %lld outside views; Embree %.3f s (%.0f guns/s), EGL %.3f s (%.0f guns/s: cull %.2f, submit %.2f, wait "
      "%.2f, "
      "decide %.2f, refine %.2f)\n",
      label.c_str(), static_cast<int>(a.guns), static_cast<int>(a.samples), static_cast<long long>(a.candidates),
      static_cast<long long>(a.embree_occluded()), static_cast<long long>(a.embree_only + a.egl_only),
      static_cast<long long>(a.embree_only), static_cast<long long>(a.egl_only),
      static_cast<long long>(a.oracle_with_egl), 100 * a.pair_agreement, 100 * a.occluded_agreement,
      100 * a.thickness_agreement, 100 * a.worst_thickness,
      a.stats.views ? double(a.stats.triangles_drawn) / double(a.stats.views) : 0.0,
      a.stats.views ? double(a.stats.thin_faces) / double(a.stats.views) : 0.0,
      static_cast<long long>(a.stats.pairs_refined),
      a.stats.pairs_rendered ? 100.0 * double(a.stats.pairs_refined) / double(a.stats.pairs_rendered) : 0.0,
      static_cast<long long>(a.stats.pairs_outside_view), a.embree_seconds, a.guns / std::max(1e-9, a.embree_seconds),
      a.egl_seconds, a.guns / std::max(1e-9, a.egl_seconds), a.stats.cull_seconds, a.stats.submit_seconds,
      a.stats.wait_seconds, a.stats.decide_seconds, a.stats.refine_seconds);
  std::fflush(stdout);
}

}  // namespace sprayplan::test
