#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>

#include "sprayplan/coating.h"
#include "sprayplan/guns.h"
#include "sprayplan/random.h"
#include "sprayplan/sampling.h"
#include "sprayplan/shapes.h"
#include "sprayplan/visibility.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

struct Scene {
  Mesh mesh;
  SurfacePoints samples;
  Points base, dir;
  Eigen::VectorXd d;
};

Scene make_scene(Mesh mesh, double sample_spacing, double gun_spacing, double distance = 48.75) {
  Scene s;
  s.mesh = std::move(mesh);
  const MeshTopology topo = build_topology(s.mesh);
  TurkOptions t;
  t.spacing_mm = sample_spacing;
  t.iterations = 10;
  s.samples = distribute_points(s.mesh, topo, t);
  const GunSurface gs = build_gun_surface(s.mesh, topo, 0);
  t.spacing_mm = gun_spacing;
  t.seed = 2;
  const SurfacePoints g = distribute_points(gs.mesh, gs.topology, t);
  s.base = g.position;
  s.dir = interpolate_directions(gs, g);
  s.d = Eigen::VectorXd::Constant(s.base.rows(), distance);
  return s;
}

bool same_pairs(const PairSet& a, const PairSet& b) { return a.offsets == b.offsets && a.samples == b.samples; }

/// Pairs in one set and not the other, both directions.
std::int64_t pair_difference(const PairSet& a, const PairSet& b) {
  std::int64_t diff = 0;
  for (Index j = 0; j < a.num_guns(); ++j) {
    std::vector<Index> x(a.samples.begin() + a.offsets[j], a.samples.begin() + a.offsets[j + 1]);
    std::vector<Index> y(b.samples.begin() + b.offsets[j], b.samples.begin() + b.offsets[j + 1]);
    std::vector<Index> sym;
    std::set_symmetric_difference(x.begin(), x.end(), y.begin(), y.end(), std::back_inserter(sym));
    diff += static_cast<std::int64_t>(sym.size());
  }
  return diff;
}

TEST(Visibility, ConeQueryMatchesBruteForceOnCurvedParts) {
  for (Shape shape : {Shape::kPlane, Shape::kSphere, Shape::kInteriorCylinder, Shape::kSaddle}) {
    ShapeOptions so;
    so.edge_length_mm = 5;
    const Scene s = make_scene(generate_shape(shape, so), 6, 12);
    const VisibilityOptions opt;
    const SampleIndex index(s.samples.position, s.samples.normal);
    const PairSet brute = brute_force_candidates(s.samples.position, s.samples.normal, s.base, s.dir, opt);
    PairSet fast;
    fast.offsets.assign(1, 0);
    std::vector<Index> list;
    for (Index j = 0; j < s.base.rows(); ++j) {
      list.clear();
      index.cone_candidates(s.base.row(j).transpose(), s.dir.row(j).transpose(), opt.distance_min_mm,
                            opt.distance_max_mm, std::cos(opt.opening_angle_deg * std::numbers::pi / 180), list);
      fast.samples.insert(fast.samples.end(), list.begin(), list.end());
      fast.offsets.push_back(static_cast<std::int64_t>(fast.samples.size()));
    }
    EXPECT_TRUE(same_pairs(brute, fast)) << shape_name(shape);
    EXPECT_GT(brute.size(), 10 * s.base.rows()) << shape_name(shape);
  }
}

TEST(Visibility, PointsInLeafOrderAreTheirOwnLeafOrderAndQueriesStayExact) {
  ShapeOptions so;
  so.edge_length_mm = 5;
  const Scene s = make_scene(generate_shape(Shape::kSaddle, so), 3, 9);
  const SampleIndex index(s.samples.position, s.samples.normal);
  const std::vector<Index>& order = index.leaf_order();
  const Index m = s.samples.size();
  ASSERT_EQ(static_cast<Index>(order.size()), m);
  std::vector<Index> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (Index i = 0; i < m; ++i) ASSERT_EQ(sorted[static_cast<size_t>(i)], i) << "leaf order is a permutation";
  // The sampler numbers its points by face, not by place: its order is not the leaf order.
  std::int64_t moved = 0;
  for (Index i = 0; i < m; ++i) moved += order[static_cast<size_t>(i)] != i;
  EXPECT_GT(moved, m / 2);
  Points p(m, 3), n(m, 3);
  for (Index k = 0; k < m; ++k) {
    p.row(k) = s.samples.position.row(order[static_cast<size_t>(k)]);
    n.row(k) = s.samples.normal.row(order[static_cast<size_t>(k)]);
  }
  // Renumbered so, a new index has the same leaves, each of consecutive numbers: its leaf order
  // is the identity, which is what lets its queries come out ascending with no sort.
  const SampleIndex renumbered(p, n);
  for (Index k = 0; k < m; ++k) ASSERT_EQ(renumbered.leaf_order()[static_cast<size_t>(k)], k);
  const VisibilityOptions opt;
  const PairSet brute = brute_force_candidates(p, n, s.base, s.dir, opt);
  std::vector<Index> list;
  for (Index j = 0; j < s.base.rows(); ++j) {
    list.clear();
    renumbered.cone_candidates(s.base.row(j).transpose(), s.dir.row(j).transpose(), opt.distance_min_mm,
                               opt.distance_max_mm, std::cos(opt.opening_angle_deg * std::numbers::pi / 180), list);
    ASSERT_EQ(list, std::vector<Index>(brute.samples.begin() + brute.offsets[j],
                                       brute.samples.begin() + brute.offsets[j + 1]))
        << "gun " << j;
  }
  EXPECT_GT(brute.size(), 10 * s.base.rows());
}

TEST(Visibility, ChunksOfGunsGiveTheSamePairsAsOneCallPerGunRange) {
  // More guns than the first chunk (2,048) holds: the pairs must not depend on how the guns
  // are cut into chunks, so one call over all equals calls over any split of the guns.
  ShapeOptions so;
  so.edge_length_mm = 5;
  const Scene s = make_scene(generate_shape(Shape::kSaddle, so), 4, 2.5);
  ASSERT_GT(s.base.rows(), 5000);
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  auto embree = make_embree_backend(s.mesh);
  VisibilitySummary all;
  const PairSet whole = compute_visibility(index, s.base, s.dir, s.d, opt, *embree, &all);
  PairSet pieces;
  std::int64_t candidates = 0;
  for (const auto& [a, b] : {std::pair<Index, Index>{0, 777}, {777, 3001}, {3001, s.base.rows()}}) {
    VisibilitySummary sum;
    const PairSet part = compute_visibility(index, s.base.middleRows(a, b - a), s.dir.middleRows(a, b - a),
                                            s.d.segment(a, b - a), opt, *embree, &sum);
    for (Index j = 0; j < part.num_guns(); ++j) {
      pieces.samples.insert(pieces.samples.end(), part.samples.begin() + part.offsets[j],
                            part.samples.begin() + part.offsets[j + 1]);
      pieces.offsets.push_back(static_cast<std::int64_t>(pieces.samples.size()));
    }
    candidates += sum.candidates;
  }
  EXPECT_TRUE(same_pairs(whole, pieces));
  EXPECT_EQ(all.candidates, candidates);
  EXPECT_GT(whole.size(), 20 * s.base.rows());
}

TEST(Visibility, ConeHasNoLengthLimitPastAStep) {
  // An upper plane (x < 0, z = 0) and, 100 mm lower, a second plane (x > 0). Guns near the
  // upper plane's edge have cones reaching past it onto the lower plane, some 150 mm away, far
  // beyond the footprint: those pairs are visible and must be found.
  Mesh upper = test::grid_plane(100, 100, 4), lower = test::grid_plane(100, 100, 4);
  upper.vertices.col(0).array() -= 50;
  lower.vertices.col(0).array() += 50;
  lower.vertices.col(2).array() -= 100;
  Mesh both;
  both.vertices.resize(upper.num_vertices() + lower.num_vertices(), 3);
  both.vertices << upper.vertices, lower.vertices;
  both.faces.resize(upper.num_faces() + lower.num_faces(), 3);
  both.faces << upper.faces, (lower.faces.array() + upper.num_vertices()).matrix();
  Scene s = make_scene(both, 4, 6);
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  auto embree = make_embree_backend(s.mesh);
  auto brute = make_brute_force_backend(s.mesh);
  const PairSet pe = compute_visibility(index, s.base, s.dir, s.d, opt, *embree);
  const PairSet pb = compute_visibility(index, s.base, s.dir, s.d, opt, *brute);
  EXPECT_TRUE(same_pairs(pe, pb));
  std::int64_t far = 0;
  for (Index j = 0; j < pe.num_guns(); ++j)
    for (std::int64_t p = pe.offsets[j]; p < pe.offsets[j + 1]; ++p)
      if (s.base(j, 2) > -1 && s.samples.position(pe.samples[p], 2) < -99) ++far;
  EXPECT_GT(far, 100);
}

TEST(Visibility, OccludingTriangleShadowsThePlane) {
  Mesh plane = test::grid_plane(100, 100, 5);
  // A triangle 20 mm above the centre, between the guns (at 48.75 mm) and the plane.
  const Index v0 = plane.num_vertices();
  plane.vertices.conservativeResize(v0 + 3, 3);
  plane.vertices.row(v0) << -15, -15, 20;
  plane.vertices.row(v0 + 1) << 15, -15, 20;
  plane.vertices.row(v0 + 2) << 0, 15, 20;
  plane.faces.conservativeResize(plane.num_faces() + 1, 3);
  plane.faces.row(plane.num_faces() - 1) << v0, v0 + 1, v0 + 2;

  Scene s = make_scene(test::grid_plane(100, 100, 5), 3, 8);  // samples and guns on the plane only
  s.mesh = plane;
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  auto embree = make_embree_backend(s.mesh);
  auto brute = make_brute_force_backend(s.mesh);
  auto none = make_brute_force_backend(test::grid_plane(100, 100, 5));
  VisibilitySummary se, sb, sn;
  const PairSet pe = compute_visibility(index, s.base, s.dir, s.d, opt, *embree, &se);
  const PairSet pb = compute_visibility(index, s.base, s.dir, s.d, opt, *brute, &sb);
  const PairSet pn = compute_visibility(index, s.base, s.dir, s.d, opt, *none, &sn);
  EXPECT_TRUE(same_pairs(pe, pb));
  EXPECT_EQ(sn.visible, sn.candidates);  // the plane alone hides nothing from guns above it
  const std::int64_t shadowed = sn.visible - se.visible;
  EXPECT_GT(shadowed, 1000);
  // Every gun right above the triangle's centre sees nothing below it.
  for (Index j = 0; j < s.base.rows(); ++j) {
    if (s.base.row(j).head<2>().norm() > 3) continue;
    for (std::int64_t p = pe.offsets[j]; p < pe.offsets[j + 1]; ++p)
      EXPECT_GT(s.samples.position.row(pe.samples[p]).head<2>().norm(), 5.0);
  }
}

TEST(Visibility, InsideUChannelEmbreeMatchesBruteForce) {
  // 30 mm wide and 60 deep: a gun standing 48.75 mm off one wall is beyond the other wall,
  // which hides most of the first wall's lower part from it.
  const Scene s = make_scene(test::u_channel(30, 60, 100, 3), 3, 6);
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  auto embree = make_embree_backend(s.mesh);
  auto brute = make_brute_force_backend(s.mesh);
  VisibilitySummary se, sb;
  const PairSet pe = compute_visibility(index, s.base, s.dir, s.d, opt, *embree, &se);
  const PairSet pb = compute_visibility(index, s.base, s.dir, s.d, opt, *brute, &sb);
  EXPECT_EQ(se.candidates, sb.candidates);
  // Float rounding in Embree can flip a grazing pair; allow one in ten thousand.
  EXPECT_LE(pair_difference(pe, pb), std::max<std::int64_t>(2, se.candidates / 10000));
  // The walls occlude a good share of the candidates.
  EXPECT_LT(sb.visible, sb.candidates * 9 / 10);
  // A gun high on the left wall sees nothing of the left wall below the right wall's shadow.
  for (Index j = 0; j < s.base.rows(); ++j) {
    if (s.base(j, 0) > -14.9 || s.base(j, 2) < 50) continue;
    for (std::int64_t p = pe.offsets[j]; p < pe.offsets[j + 1]; ++p) {
      const Eigen::Vector3d q = s.samples.position.row(pe.samples[p]);
      const Eigen::Vector3d g = s.base.row(j) + 48.75 * s.dir.row(j);
      if (q.x() > -14.9) continue;
      // The segment from g to q crosses x = 15 at height z; it must be above the wall's top.
      const double t = (g.x() - 15) / (g.x() - q.x());
      EXPECT_GE(g.z() + t * (q.z() - g.z()), 60 - 1e-6);
    }
  }
}

TEST(Visibility, GunThatSeesNothing) {
  Scene s = make_scene(test::grid_plane(100, 100, 5), 4, 50);
  s.dir.col(2) *= -1;  // guns below the plane, spraying away from it
  const VisibilityOptions opt;
  const SampleIndex index(s.samples.position, s.samples.normal);
  auto embree = make_embree_backend(s.mesh);
  VisibilitySummary sum;
  const PairSet p = compute_visibility(index, s.base, s.dir, s.d, opt, *embree, &sum);
  EXPECT_EQ(p.size(), 0);
  EXPECT_EQ(sum.candidates, 0);
  EXPECT_EQ(p.num_guns(), s.base.rows());
}

TEST(Visibility, TheCurrentConeHoldsEveryPairThatDeposits) {
  // The finished cover's pair set (cones at the guns' own distances) is a subset of the d_max
  // set, and the coating from either is the same: the pairs left out deposit nothing.
  Scene s = make_scene(test::u_channel(30, 60, 100, 3), 3, 6);
  Random rng(9);
  for (Index j = 0; j < s.d.size(); ++j) s.d[j] = 32.5 + 32.5 * rng.uniform();
  const SampleIndex index(s.samples.position, s.samples.normal);
  auto embree = make_embree_backend(s.mesh);
  VisibilityOptions wide, exact;
  exact.at_current_distance = true;
  VisibilitySummary sw, se;
  const PairSet pw = compute_visibility(index, s.base, s.dir, s.d, wide, *embree, &sw);
  const PairSet pe = compute_visibility(index, s.base, s.dir, s.d, exact, *embree, &se);
  EXPECT_LT(se.candidates, sw.candidates);
  for (Index j = 0; j < pe.num_guns(); ++j)
    EXPECT_TRUE(std::includes(pw.samples.begin() + pw.offsets[j], pw.samples.begin() + pw.offsets[j + 1],
                              pe.samples.begin() + pe.offsets[j], pe.samples.begin() + pe.offsets[j + 1]));
  const DepositionModel model;
  const GunState guns{s.base, s.dir, s.d, Eigen::VectorXd::Constant(s.d.size(), 0.4)};
  EXPECT_EQ(simulate_thickness(model, s.samples.position, s.samples.normal, guns, pw),
            simulate_thickness(model, s.samples.position, s.samples.normal, guns, pe));
}

TEST(Visibility, TransposeListsEveryPairOnce) {
  const Scene s = make_scene(test::grid_plane(60, 60, 5), 4, 8);
  const SampleIndex index(s.samples.position, s.samples.normal);
  auto embree = make_embree_backend(s.mesh);
  const PairSet p = compute_visibility(index, s.base, s.dir, s.d, VisibilityOptions{}, *embree);
  const PairsBySample t = transpose(p, s.samples.size(), true);
  ASSERT_EQ(t.offsets.back(), p.size());
  std::vector<int> seen(static_cast<size_t>(p.size()), 0);
  for (Index i = 0; i < s.samples.size(); ++i)
    for (std::int64_t k = t.offsets[i]; k < t.offsets[i + 1]; ++k) {
      EXPECT_EQ(p.samples[t.pair[k]], i);
      EXPECT_GE(t.pair[k], p.offsets[t.gun[k]]);
      EXPECT_LT(t.pair[k], p.offsets[t.gun[k] + 1]);
      ++seen[t.pair[k]];
    }
  for (int c : seen) EXPECT_EQ(c, 1);
}

}  // namespace
}  // namespace sprayplan
