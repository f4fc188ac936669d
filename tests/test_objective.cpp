#include <gtest/gtest.h>
#include <omp.h>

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

  // Z_e through the independent simulation (the model's tables and exact acos there; in the
  // objective's float kernel, tables resampled against tan θ and cos θ_imp: the budget of
  // ObjectiveOptions::single_precision, 1e-5 of the thickness).
  const GunState guns{p.base, p.dir, d, t};
  const Eigen::VectorXd a = simulate_thickness(p.model, p.samples.position, p.samples.normal, guns, p.pairs);
  ASSERT_GT(a.minCoeff(), 0.0);
  EXPECT_LT(((obj.thickness(d, t) - a).array() / a.array()).abs().maxCoeff(), 1e-5);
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
  for (Index i = 0; i < m; ++i)
    S[i] = 0.8 + 0.4 * rng.uniform(), w[i] = 0.5 + rng.uniform(), bg[i] = 0.1 * rng.uniform();
  // The double kernel: the float one's Z steps by its rounding (1e-7 of a pair's f) as d
  // moves, which differences over 1e-4 mm would read as slope; it is held to the double one below.
  ObjectiveOptions in_double;
  in_double.single_precision = false;
  Objective obj(p.model, p.samples.position, p.samples.normal, S, p.base, p.dir, p.pairs, in_double);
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

// The float kernel against the double one and both against the deposition model, on a plane big
// enough for many blocks (so that the blocks' sums and the sample order are exercised), with
// weights, a background and a mask-like spread of targets.
TEST(Objective, SinglePrecisionKernelStaysWithinItsBudget) {
  const Problem p = make_problem(test::grid_plane(240, 200, 5), 4, 6, 51);
  const Index n = static_cast<Index>(p.base.rows()), m = p.samples.size();
  Random rng(5);
  Eigen::VectorXd d(n), t(n), S(m), w(m), bg(m);
  for (Index j = 0; j < n; ++j) d[j] = 33 + 31 * rng.uniform(), t[j] = 0.1 + 0.5 * rng.uniform();
  for (Index i = 0; i < m; ++i)
    S[i] = 0.8 + 0.4 * rng.uniform(), w[i] = 0.5 + rng.uniform(), bg[i] = 0.05 * rng.uniform();
  ObjectiveOptions in_double;
  in_double.single_precision = false;
  Objective fo(p.model, p.samples.position, p.samples.normal, S, p.base, p.dir, p.pairs, ObjectiveOptions{});
  Objective dob(p.model, p.samples.position, p.samples.normal, S, p.base, p.dir, p.pairs, in_double);
  ASSERT_GT(fo.kernel_blocks(), 10);
  for (Objective* o : {&fo, &dob}) {
    o->set_weights(w);
    o->set_background(bg);
    o->hold_means(d, t);
  }
  // Both kernels against the model itself (exact acos, its own tables): the resampled tables
  // cost at most 2e-5 of a pair's f near a bend of ζ, much less of a sum of ~100 pairs.
  const GunState guns{p.base, p.dir, d, t};
  const Eigen::VectorXd exact = simulate_thickness(p.model, p.samples.position, p.samples.normal, guns, p.pairs);
  const Eigen::VectorXd af = fo.thickness(d, t), ad = dob.thickness(d, t);
  auto rel = [](const Eigen::VectorXd& x, const Eigen::VectorXd& ref) {
    return ((x - ref).array().abs() / ref.array().abs()).maxCoeff();
  };
  EXPECT_LT(rel(ad - bg, exact), 1e-5);
  EXPECT_LT(rel(af - bg, exact), 1e-5);
  // The float kernel against the double one: its own rounding only.
  EXPECT_LT(rel(af, ad), 2e-6);
  Eigen::VectorXd gdf, gtf, gdd, gtd;
  std::vector<Index> mkf, mkd;
  const Objective::Terms zf = fo.evaluate(d, t, &gdf, &gtf, &mkf), zd = dob.evaluate(d, t, &gdd, &gtd, &mkd);
  EXPECT_NEAR(zf.z, zd.z, 1e-6 * zd.z);
  // The gradient, held to its largest component (each is a sum of r_i ∂f/∂d with residuals of
  // either sign). ∂f/∂d is the slope of a table segment: where float and double round a pair to
  // neighbouring segments of H, it differs by their slopes' step (3e-4 of the slope), which a
  // few guns show; every other gun carries the float rounding alone.
  EXPECT_LT((gtf - gtd).cwiseAbs().maxCoeff(), 1e-5 * gtd.cwiseAbs().maxCoeff());
  EXPECT_LT((gdf - gdd).cwiseAbs().maxCoeff(), 2e-4 * gdd.cwiseAbs().maxCoeff());
  Index beyond = 0;
  for (Index j = 0; j < n; ++j) beyond += std::abs(gdf[j] - gdd[j]) > 1e-6 * gdd.cwiseAbs().maxCoeff() ? 1 : 0;
  EXPECT_LE(beyond, n / 100);
  // M_k counts pairs with f > 0: only a pair at the cone's rim may land apart.
  std::int64_t differ = 0, total = 0;
  for (Index j = 0; j < n; ++j) differ += std::abs(mkf[j] - mkd[j]), total += mkd[j];
  EXPECT_LT(differ, total / 10000 + 2);
  Eigen::VectorXd hdf, htf, hdd, htd;
  fo.curvature_diagonal(d, t, hdf, htf);
  dob.curvature_diagonal(d, t, hdd, htd);
  EXPECT_LT(((htf - htd).array() / htd.array()).abs().maxCoeff(), 1e-5);
  EXPECT_LT(((hdf - hdd).array() / hdd.array()).abs().maxCoeff(), 1e-4);

  // ∂Z/∂t_j without smoothness, by its definition through the model's own f:
  // (2Q/(M S̄²)) Σ_i w_i (A_i − S_i) f_ij, summed here gun by gun, there block by block.
  ObjectiveOptions data_only = in_double;
  data_only.cd = data_only.ct = 0;
  Objective plain(p.model, p.samples.position, p.samples.normal, S, p.base, p.dir, p.pairs, data_only);
  plain.set_weights(w);
  plain.set_background(bg);
  plain.hold_means(d, t);
  Eigen::VectorXd pgd, pgt;
  plain.evaluate(d, t, &pgd, &pgt);
  const double q = p.model.flow_rate(), smean = S.mean();
  const Eigen::VectorXd a_exact = exact + bg;
  Eigen::VectorXd ref(n);
  for (Index j = 0; j < n; ++j) {
    double g = 0;
    const Eigen::Vector3d pos = p.base.row(j) + d[j] * p.dir.row(j), axis = -p.dir.row(j).transpose();
    for (std::int64_t k = p.pairs.offsets[j]; k < p.pairs.offsets[j + 1]; ++k) {
      const Index i = p.pairs.samples[k];
      g += w[i] * (a_exact[i] - S[i]) *
           p.model.influence(p.samples.position.row(i).data(), p.samples.normal.row(i).data(), pos.data(), axis.data());
    }
    ref[j] = g * 2 * q / (m * smean * smean);
  }
  ASSERT_GT(ref.cwiseAbs().maxCoeff(), 0);
  EXPECT_LT((pgt - ref).cwiseAbs().maxCoeff(), 1e-4 * ref.cwiseAbs().maxCoeff());
}

// Blocks are the unit of work and every sum runs in block order: the same bits for any thread
// count (the project's rule asks it only per thread count).
TEST(Objective, SameBitsForAnyThreadCount) {
  const Problem p = make_problem(test::grid_plane(200, 160, 5), 4, 6, 61);
  const Index n = static_cast<Index>(p.base.rows());
  Random rng(6);
  Eigen::VectorXd d(n), t(n);
  for (Index j = 0; j < n; ++j) d[j] = 33 + 31 * rng.uniform(), t[j] = 0.1 + 0.5 * rng.uniform();
  Objective obj(p.model, p.samples.position, p.samples.normal, Eigen::VectorXd::Ones(p.samples.size()), p.base, p.dir,
                p.pairs, ObjectiveOptions{});
  ASSERT_GT(obj.kernel_blocks(), 4);
  obj.hold_means(d, t);
  const int before = omp_get_max_threads();
  std::vector<Eigen::VectorXd> gds, gts, hds;
  std::vector<double> zs;
  for (int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    Eigen::VectorXd gd, gt, hd, ht;
    zs.push_back(obj.evaluate(d, t, &gd, &gt).z);
    obj.curvature_diagonal(d, t, hd, ht);
    gds.push_back(gd), gts.push_back(gt), hds.push_back(hd);
  }
  omp_set_num_threads(before);
  for (size_t k = 1; k < zs.size(); ++k) {
    EXPECT_EQ(zs[k], zs[0]);
    EXPECT_EQ((gds[k] - gds[0]).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((gts[k] - gts[0]).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((hds[k] - hds[0]).cwiseAbs().maxCoeff(), 0.0);
  }
}

// The Gauss–Newton matrix against its definition: Z is quadratic in t, so H's t-block is Z's
// Hessian there (central differences of the gradient are exact up to rounding); and
// uᵀHv = (2/(M S_mean²)) Σ_i w_i (J u)_i (J v)_i + the smoothness terms' uᵀHv, with J u taken by
// central differences of the thickness.
TEST(Objective, GaussNewtonProductsMatchTheirDefinition) {
  const Problem p = make_problem(test::grid_plane(50, 50, 5), 5, 9, 71);
  const Index n = static_cast<Index>(p.base.rows()), m = p.samples.size();
  Random rng(7);
  Eigen::VectorXd d(n), t(n), S(m), w(m), ud(n), ut(n), vd(n), vt(n);
  for (Index j = 0; j < n; ++j) {
    d[j] = 35 + 27 * rng.uniform(), t[j] = 0.1 + 0.5 * rng.uniform();
    ud[j] = rng.uniform() - 0.5, ut[j] = 0.01 * (rng.uniform() - 0.5);
    vd[j] = rng.uniform() - 0.5, vt[j] = 0.01 * (rng.uniform() - 0.5);
  }
  for (Index i = 0; i < m; ++i) S[i] = 0.8 + 0.4 * rng.uniform(), w[i] = 0.5 + rng.uniform();
  ObjectiveOptions in_double;
  in_double.single_precision = false;
  Objective obj(p.model, p.samples.position, p.samples.normal, S, p.base, p.dir, p.pairs, in_double);
  obj.set_weights(w);
  obj.hold_means(d, t);
  Eigen::VectorXd gd, gt, hd, ht;
  const Objective::Terms z = obj.linearise(d, t, gd, gt);
  Eigen::VectorXd gd0, gt0;
  EXPECT_EQ(z.z, obj.evaluate(d, t, &gd0, &gt0).z);
  EXPECT_EQ((gd - gd0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((gt - gt0).cwiseAbs().maxCoeff(), 0.0);

  // The t-block, smoothness included.
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  obj.gauss_newton_product(zero, vt, hd, ht);
  const double h = 1e-3;
  Eigen::VectorXd gdp, gtp, gdm, gtm;
  obj.evaluate(d, t + h * vt, &gdp, &gtp);
  obj.evaluate(d, t - h * vt, &gdm, &gtm);
  const Eigen::VectorXd fd_t = (gtp - gtm) / (2 * h);
  EXPECT_LT((ht - fd_t).cwiseAbs().maxCoeff(), 1e-7 * fd_t.cwiseAbs().maxCoeff());
  EXPECT_GT(fd_t.cwiseAbs().maxCoeff(), 0.0);

  // uᵀHv with both blocks.
  ObjectiveOptions no_smoothing = in_double;
  no_smoothing.cd = no_smoothing.ct = 0;
  Objective data(p.model, p.samples.position, p.samples.normal, S, p.base, p.dir, p.pairs, no_smoothing);
  data.set_weights(w);
  data.hold_means(d, t);
  data.linearise(d, t, gd, gt);
  data.gauss_newton_product(vd, vt, hd, ht);
  const double uhv = ud.dot(hd) + ut.dot(ht);
  const double e = 1e-4;
  const Eigen::VectorXd ju =
      (data.thickness(d + e * ud, t + e * ut) - data.thickness(d - e * ud, t - e * ut)) / (2 * e);
  const Eigen::VectorXd jv =
      (data.thickness(d + e * vd, t + e * vt) - data.thickness(d - e * vd, t - e * vt)) / (2 * e);
  const double s_mean = S.mean();
  const double expected = 2.0 / (m * s_mean * s_mean) * (w.array() * ju.array() * jv.array()).sum();
  EXPECT_NEAR(uhv, expected, 1e-5 * std::abs(expected));
  // Symmetric.
  Eigen::VectorXd hud, hut;
  data.gauss_newton_product(ud, ut, hud, hut);
  EXPECT_NEAR(vd.dot(hud) + vt.dot(hut), uhv, 1e-12 * std::abs(uhv));

  // The diagonal is what curvature_diagonal gives (up to the kept pairs' float) and what the
  // products give on unit vectors.
  Eigen::VectorXd dd, dt, cd, ct;
  obj.linearise(d, t, gd, gt);
  obj.gauss_newton_diagonal(dd, dt);
  obj.curvature_diagonal(d, t, cd, ct);
  EXPECT_LT((dd - cd).cwiseAbs().maxCoeff(), 1e-6 * cd.cwiseAbs().maxCoeff());
  EXPECT_LT((dt - ct).cwiseAbs().maxCoeff(), 1e-6 * ct.cwiseAbs().maxCoeff());
  for (Index j : {Index{0}, n / 2, n - 1}) {
    Eigen::VectorXd unit = zero;
    unit[j] = 1;
    obj.gauss_newton_product(unit, zero, hd, ht);
    EXPECT_NEAR(hd[j], dd[j], 1e-9 * std::abs(dd[j])) << j;
    obj.gauss_newton_product(zero, unit, hd, ht);
    EXPECT_NEAR(ht[j], dt[j], 1e-9 * std::abs(dt[j])) << j;
  }
  EXPECT_GT(obj.jacobian_pair_passes(), 0);
}

TEST(Objective, GaussNewtonProductSameBitsForAnyThreadCount) {
  const Problem p = make_problem(test::grid_plane(200, 160, 5), 4, 6, 61);
  const Index n = static_cast<Index>(p.base.rows());
  Random rng(8);
  Eigen::VectorXd d(n), t(n), vd(n), vt(n);
  for (Index j = 0; j < n; ++j)
    d[j] = 33 + 31 * rng.uniform(), t[j] = 0.1 + 0.5 * rng.uniform(), vd[j] = rng.uniform(), vt[j] = rng.uniform();
  Objective obj(p.model, p.samples.position, p.samples.normal, Eigen::VectorXd::Ones(p.samples.size()), p.base, p.dir,
                p.pairs, ObjectiveOptions{});
  ASSERT_GT(obj.kernel_blocks(), 4);
  obj.hold_means(d, t);
  const int before = omp_get_max_threads();
  std::vector<Eigen::VectorXd> hds, hts;
  for (int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    Eigen::VectorXd gd, gt, hd, ht;
    obj.linearise(d, t, gd, gt);
    obj.gauss_newton_product(vd, vt, hd, ht);
    hds.push_back(hd), hts.push_back(ht);
  }
  omp_set_num_threads(before);
  for (size_t k = 1; k < hds.size(); ++k) {
    EXPECT_EQ((hds[k] - hds[0]).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((hts[k] - hts[0]).cwiseAbs().maxCoeff(), 0.0);
  }
}

}  // namespace
}  // namespace sprayplan
