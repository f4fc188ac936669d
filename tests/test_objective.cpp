#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "sprayplan/coating.h"
#include "sprayplan/guns.h"
#include "sprayplan/objective.h"
#include "sprayplan/random.h"
#include "sprayplan/sampling.h"
#include "sprayplan/shapes.h"
#include "test_meshes.h"
#include "test_problems.h"

namespace sprayplan {
namespace {

struct Problem {
  Mesh mesh;
  SurfacePoints samples;
  Points base, dir;
  PairSet pairs;
  DepositionModel model;
};

Problem make_problem(const Mesh& mesh, double sample_spacing, double gun_spacing, std::uint64_t seed) {
  Problem p;
  p.mesh = mesh;
  const MeshTopology topo = build_topology(mesh);
  TurkOptions t;
  t.spacing_mm = sample_spacing;
  t.iterations = 10;
  t.seed = seed;
  p.samples = distribute_points(mesh, topo, t);
  const GunSurface gs = build_gun_surface(mesh, topo, 10);
  t.spacing_mm = gun_spacing;
  t.seed = seed + 1;
  const SurfacePoints g = distribute_points(gs.mesh, gs.topology, t);
  p.base = g.position;
  p.dir = interpolate_directions(gs, g);
  const SampleIndex index(p.samples.position, p.samples.normal);
  auto embree = make_embree_backend(mesh);
  p.pairs = compute_visibility(index, p.base, p.dir, Eigen::VectorXd::Constant(p.base.rows(), 48.75),
                               VisibilityOptions{}, *embree);
  return p;
}

TEST(Objective, TermsMatchTheirDefinitions) {
  const Problem p = make_problem(test::grid_plane(60, 60, 5), 4, 8, 11);
  const Index n = static_cast<Index>(p.base.rows()), m = p.samples.size();
  Random rng(2);
  Eigen::VectorXd d(n), t(n), S(m), w(m);
  for (Index j = 0; j < n; ++j) d[j] = 32.5 + 32.5 * rng.uniform(), t[j] = 0.2 + 0.4 * rng.uniform();
  for (Index i = 0; i < m; ++i) S[i] = 0.8 + 0.4 * rng.uniform(), w[i] = 0.5 + rng.uniform();
  ObjectiveOptions opt;
  Objective obj(p.model, p.samples.position, p.samples.normal, S, p.base, p.dir, p.pairs, opt);
  obj.set_weights(w);
  obj.hold_means(d, t);
  const Objective::Terms z = obj.evaluate(d, t);

  // Z_e through the independent simulation (exact acos there, the 2e-8 rad one in the
  // objective: thicknesses agree to 1e-6 of themselves).
  const GunState guns{p.base, p.dir, d, t};
  const Eigen::VectorXd a = simulate_thickness(p.model, p.samples.position, p.samples.normal, guns, p.pairs);
  ASSERT_GT(a.minCoeff(), 0.0);
  EXPECT_LT(((obj.thickness(d, t) - a).array() / a.array()).abs().maxCoeff(), 1e-6);
  const double ze = (w.array() * ((S - a).array() / S.mean()).square()).mean();
  EXPECT_NEAR(z.ze, ze, 1e-5 * ze);

  // Smoothness by brute-force neighbours.
  double zd = 0, zt = 0, gap = 0;
  for (Index j = 0; j < n; ++j) {
    std::vector<std::pair<double, Index>> c;
    for (Index l = 0; l < n; ++l)
      if (l != j) c.emplace_back((p.base.row(l) - p.base.row(j)).squaredNorm(), l);
    std::sort(c.begin(), c.end());
    double ws = 0, tint = 0, mean_dist = 0;
    Eigen::Vector3d gint = Eigen::Vector3d::Zero();
    for (int q = 0; q < 6; ++q) ws += 1 / c[q].first;
    for (int q = 0; q < 6; ++q) {
      const double wk = 1 / c[q].first / ws;
      const Index l = c[q].second;
      tint += wk * t[l];
      gint += wk * (p.base.row(l) + d[l] * p.dir.row(l)).transpose();
      mean_dist += std::sqrt(c[q].first) / 6;
    }
    const double dint = (gint - p.base.row(j).transpose()).dot(p.dir.row(j));
    zd += std::pow((d[j] - dint) / d.mean(), 2) / n;
    zt += std::pow((t[j] - tint) / t.mean(), 2) / n;
    gap += mean_dist / n;
  }
  EXPECT_NEAR(obj.gap_mean(), gap, 1e-12 * gap);
  EXPECT_NEAR(z.zd, zd, 1e-10 * zd);
  EXPECT_NEAR(z.zt, zt, 1e-10 * zt);
  EXPECT_NEAR(z.z, z.ze + 5 / gap * zd + 5 / gap * zt, 1e-10 * z.z);
}

/// Central differences, checked against the halved step so that a table breakpoint or the cone
/// edge inside the step shows up as disagreement and is skipped.
void check_gradient(const Mesh& mesh, std::uint64_t seed) {
  const Problem p = make_problem(mesh, 5, 9, seed);
  const Index n = static_cast<Index>(p.base.rows()), m = p.samples.size();
  Random rng(seed);
  Eigen::VectorXd d(n), t(n), S(m), w(m), bg(m);
  for (Index j = 0; j < n; ++j) d[j] = 35 + 27 * rng.uniform(), t[j] = 0.1 + 0.5 * rng.uniform();
  for (Index i = 0; i < m; ++i) S[i] = 0.8 + 0.4 * rng.uniform(), w[i] = 0.5 + rng.uniform(), bg[i] = 0.1 * rng.uniform();
  Objective obj(p.model, p.samples.position, p.samples.normal, S, p.base, p.dir, p.pairs, ObjectiveOptions{});
  obj.set_weights(w);
  obj.set_background(bg);
  obj.hold_means(d, t);
  Eigen::VectorXd gd, gt;
  std::vector<Index> mk;
  obj.evaluate(d, t, &gd, &gt, &mk);
  int checked_d = 0, checked_t = 0, skipped = 0;
  auto fd = [&](Eigen::VectorXd& x, Index j, double h) {
    const double x0 = x[j];
    x[j] = x0 + h;
    const double zp = obj.evaluate(d, t).z;
    x[j] = x0 - h;
    const double zm = obj.evaluate(d, t).z;
    x[j] = x0;
    return (zp - zm) / (2 * h);
  };
  const double scale_d = gd.cwiseAbs().maxCoeff(), scale_t = gt.cwiseAbs().maxCoeff();
  for (Index j = 0; j < n; ++j) {
    const double a1 = fd(d, j, 1e-4), a2 = fd(d, j, 5e-5);
    if (std::abs(a1 - a2) > 1e-6 * std::abs(a1) + 1e-9 * scale_d) {
      ++skipped;
    } else {
      EXPECT_NEAR(gd[j], a2, 1e-4 * std::abs(a2) + 1e-8 * scale_d) << "d " << j;
      ++checked_d;
    }
    // Z is quadratic in t: central differences are exact up to rounding.
    const double b = fd(t, j, 1e-5);
    EXPECT_NEAR(gt[j], b, 1e-4 * std::abs(b) + 1e-8 * scale_t) << "t " << j;
    ++checked_t;
    EXPECT_GE(mk[j], 0);
  }
  EXPECT_GT(checked_d, n * 8 / 10) << "skipped " << skipped;
  EXPECT_EQ(checked_t, n);
}

TEST(Objective, GradientMatchesFiniteDifferencesOnPlane) { check_gradient(test::grid_plane(50, 50, 5), 21); }

TEST(Objective, GradientMatchesFiniteDifferencesOnCurvedPart) {
  ShapeOptions so;
  so.edge_length_mm = 4;
  Mesh sphere = generate_shape(Shape::kInteriorSphere, so);
  // Keep a 60 mm patch of the cap so the test stays small.
  std::vector<Index> keep;
  for (Index f = 0; f < sphere.num_faces(); ++f) {
    const Eigen::Vector3d c = (sphere.corner(f, 0) + sphere.corner(f, 1) + sphere.corner(f, 2)) / 3;
    if (c.head<2>().norm() < 30) keep.push_back(f);
  }
  Triangles faces(static_cast<Index>(keep.size()), 3);
  for (size_t k = 0; k < keep.size(); ++k) faces.row(static_cast<Index>(k)) = sphere.faces.row(keep[k]);
  sphere.faces = faces;
  check_gradient(sphere, 31);
}

TEST(Objective, ClosedFormTimesAreMinimisers) {
  const Problem p = make_problem(test::grid_plane(80, 80, 5), 4, 6, 41);
  const Index n = static_cast<Index>(p.base.rows());
  Eigen::VectorXd S = Eigen::VectorXd::Ones(p.samples.size());
  Objective obj(p.model, p.samples.position, p.samples.normal, S, p.base, p.dir, p.pairs, ObjectiveOptions{});
  const Eigen::VectorXd d = Eigen::VectorXd::Constant(n, 48.75);
  const double tau = obj.best_common_time(d);
  ASSERT_GT(tau, 0);
  auto ze = [&](double x) { return obj.evaluate(d, Eigen::VectorXd::Constant(n, x)).ze; };
  EXPECT_LT(ze(tau), ze(tau * 1.001));
  EXPECT_LT(ze(tau), ze(tau * 0.999));

  Random rng(4);
  Eigen::VectorXd t(n);
  for (Index j = 0; j < n; ++j) t[j] = tau * (0.5 + rng.uniform());
  obj.hold_means(d, t);
  const double c = obj.best_time_scale(d, t);
  auto z = [&](double x) { return obj.evaluate(d, x * t).z; };
  EXPECT_LT(z(c), z(c * 1.001));
  EXPECT_LT(z(c), z(c * 0.999));
}

TEST(Objective, OptionsValidate) {
  std::string why;
  EXPECT_TRUE(ObjectiveOptions{}.validate(&why));
  ObjectiveOptions bad;
  bad.cd = -1;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("cd"), std::string::npos);
}

TEST(Objective, AGunWithNoNeighbourFacingItsWayIsNotPulledTowardsZero) {
  test::SmallProblem p = test::small_plane(60, 6, 8);
  const Index n = p.guns.size(), lone = n / 2;
  ASSERT_GT(n, 20);
  p.guns.direction.row(lone) << 1, 0, 0;  // faces +x: the plane's guns all face +z
  ObjectiveOptions alike;
  alike.neighbour_max_angle_deg = 40;
  Objective a = test::make_objective(p, alike), any = test::make_objective(p);
  Eigen::VectorXd d = Eigen::VectorXd::Constant(n, 48.75), t = Eigen::VectorXd::Ones(n), gd, gt;
  a.hold_means(d, t);
  any.hold_means(d, t);
  const Objective::Terms before = a.evaluate(d, t), before_any = any.evaluate(d, t);
  t[lone] = 4;
  const Objective::Terms after = a.evaluate(d, t, &gd, &gt), after_any = any.evaluate(d, t);
  // Its time enters no smoothness term: Z_t and Z_d stay as they were...
  EXPECT_NEAR(after.zt, before.zt, 1e-15);
  EXPECT_NEAR(after.zd, before.zd, 1e-15);
  // ...while under the paper's rule it is tied to its neighbours (1 + 3² / N over t_mean²).
  EXPECT_GT(after_any.zt, before_any.zt + 8.0 / n);
  // Its gradient is the data term's alone.
  Objective plain = [&] {
    ObjectiveOptions o = alike;
    o.cd = o.ct = 0;
    return test::make_objective(p, o);
  }();
  plain.hold_means(d, t);
  Eigen::VectorXd pd, pt;
  plain.evaluate(d, t, &pd, &pt);
  EXPECT_NEAR(gt[lone], pt[lone], 1e-12 * std::max(1.0, std::abs(pt[lone])));
  EXPECT_NEAR(gd[lone], pd[lone], 1e-12 * std::max(1.0, std::abs(pd[lone])));
  std::string why;
  alike.neighbour_max_angle_deg = 0;
  EXPECT_FALSE(alike.validate(&why));
  EXPECT_NE(why.find("neighbour_max_angle_deg"), std::string::npos);
}

}  // namespace
}  // namespace sprayplan
