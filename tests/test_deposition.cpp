#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numbers>

#include "sprayplan/deposition.h"
#include "sprayplan/error.h"
#include "sprayplan/random.h"

namespace sprayplan {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

std::string write_file(const std::string& name, const std::string& text) {
  std::filesystem::create_directories(SPRAYPLAN_TEST_TMP_DIR);
  std::string path = std::string(SPRAYPLAN_TEST_TMP_DIR) + "/" + name;
  std::ofstream(path) << text;
  return path;
}

/// ∫ f dA over the plane z = 0 below a gun at height d looking straight down, by a fine polar
/// quadrature (midpoint rule in r and φ).
double deposit_volume_per_second_of_flow(const DepositionModel& model, double d) {
  const double g[3] = {0, 0, d}, a[3] = {0, 0, -1}, m[3] = {0, 0, 1};
  const double rmax = d * model.tan_opening() * 1.001;
  const int nr = 4000, nphi = 16;  // axisymmetric: few φ suffice
  double sum = 0;
  for (int i = 0; i < nr; ++i) {
    const double r = (i + 0.5) * rmax / nr;
    for (int k = 0; k < nphi; ++k) {
      const double phi = (k + 0.5) * 2 * std::numbers::pi / nphi;
      const double s[3] = {r * std::cos(phi), r * std::sin(phi), 0};
      sum += model.influence(s, m, g, a) * r * (rmax / nr) * (2 * std::numbers::pi / nphi);
    }
  }
  return sum;
}

TEST(Deposition, ProfileIntegratesToOneOverTheCone) {
  const DepositionModel model;
  EXPECT_NEAR(model.profile_integral(), 1.0, 1e-12);
  // Independently: the interpolated table by a fine midpoint rule.
  const double gamma = model.opening_angle_deg() * kDeg;
  double sum = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double t = (i + 0.5) * gamma / n;
    sum += model.profile(t) * std::sin(t) * gamma / n;
  }
  EXPECT_NEAR(2 * std::numbers::pi * sum, 1.0, 1e-6);
  EXPECT_EQ(model.profile_h_per_sr().size(), 512u);
  EXPECT_DOUBLE_EQ(model.profile_h_per_sr().back(), 0.0);  // falls to zero at the edge
  EXPECT_EQ(model.efficiency_zeta().size(), 91u);
}

TEST(Deposition, NormalGunOnPlaneWithFullEfficiencyDepositsQt) {
  DepositionOptions opt;
  opt.efficiency_csv = write_file("zeta_one.csv", "impact_deg,zeta\n0,1\n90,1\n");
  const DepositionModel model(opt);
  for (double d : {32.5, 48.75, 65.0}) {
    const double v = deposit_volume_per_second_of_flow(model, d);
    EXPECT_NEAR(v, 1.0, 0.005) << d;  // Q·t·v is the volume; SPEC: within 0.5 %
    EXPECT_NEAR(v, 1.0, 1e-4) << d;   // the quadrature is in fact far better
  }
}

TEST(Deposition, DefaultEfficiencyLosesNothingAtNormalIncidenceOnPlane) {
  // ζ = 1 up to 30°, and on a plane below a normal gun θ_imp = θ ≤ 18.33°: all lands.
  const DepositionModel model;
  EXPECT_NEAR(deposit_volume_per_second_of_flow(model, 48.75), 1.0, 1e-4);
}

TEST(Deposition, ObliqueImpactIsReducedByTheEfficiencyTable) {
  const DepositionModel model;
  const double g[3] = {0, 0, 50}, a[3] = {0, 0, -1}, s[3] = {0, 0, 0};
  const double normal[3] = {0, 0, 1};
  const double f0 = model.influence(s, normal, g, a);
  EXPECT_NEAR(f0, model.profile(0) / 2500, 1e-15);
  for (double tilt : {20.0, 45.0, 70.0, 85.0}) {
    const double m[3] = {std::sin(tilt * kDeg), 0, std::cos(tilt * kDeg)};
    const double zeta = tilt <= 30 ? 1.0 : tilt <= 60 ? 1.0 - 0.4 * (tilt - 30) / 30 : 0.6 * (90 - tilt) / 30;
    EXPECT_NEAR(model.influence(s, m, g, a), f0 * std::cos(tilt * kDeg) * zeta, 1e-12 * f0) << tilt;
  }
  // Facing away: nothing lands.
  const double back[3] = {0, 0, -1};
  EXPECT_EQ(model.influence(s, back, g, a), 0.0);
}

TEST(Deposition, FastAcosIsWithinItsBound) {
  double worst = 0;
  for (int i = 0; i <= 100000; ++i) {
    const double x = i / 100000.0;
    worst = std::max(worst, std::abs(DepositionModel::acos01(x) - std::acos(x)));
  }
  EXPECT_LT(worst, 2.5e-8);
  // And the fast influence stays within 1e-6 of the exact one on a normal and an oblique pair.
  const DepositionModel model;
  for (double tilt : {0.0, 40.0, 80.0}) {
    const double rho2 = 2500 + 100, ra = std::sqrt(2500.0), rm = -std::sqrt(rho2) * std::cos(tilt * kDeg);
    const double exact = model.influence_from_products<false>(rho2, ra, rm, std::cos(tilt * kDeg), nullptr);
    const double fast = model.influence_from_products<true>(rho2, ra, rm, std::cos(tilt * kDeg), nullptr);
    EXPECT_NEAR(fast, exact, 1e-6 * exact) << tilt;
  }
}

TEST(Deposition, ZeroOutsideTheCone) {
  const DepositionModel model;
  const double g[3] = {0, 0, 50}, a[3] = {0, 0, -1}, m[3] = {0, 0, 1};
  const double edge = 50 * std::tan(18.33 * kDeg);
  const double in[3] = {0.999 * edge, 0, 0}, out[3] = {1.001 * edge, 0, 0};
  EXPECT_GT(model.influence(in, m, g, a), 0.0);
  EXPECT_EQ(model.influence(out, m, g, a), 0.0);
}

TEST(Deposition, DistanceDerivativeMatchesFiniteDifferences) {
  const DepositionModel model;
  Random rng(3);
  int checked = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Eigen::Vector3d b(0, 0, 0), n = Eigen::Vector3d(rng.uniform() - 0.5, rng.uniform() - 0.5, 2).normalized();
    const double d = 32.5 + 32.5 * rng.uniform();
    Eigen::Vector3d s(30 * (rng.uniform() - 0.5), 30 * (rng.uniform() - 0.5), 5 * (rng.uniform() - 0.5));
    Eigen::Vector3d m = Eigen::Vector3d(0.8 * (rng.uniform() - 0.5), 0.8 * (rng.uniform() - 0.5), 1).normalized();
    const Eigen::Vector3d a = -n;
    auto f_at = [&](double dd, double* df) {
      const Eigen::Vector3d g = b + dd * n;
      return model.influence(s.data(), m.data(), g.data(), a.data(), df);
    };
    double df = 0;
    const double f = f_at(d, &df);
    if (f <= 0) continue;
    const double h = 1e-6;
    double unused;
    const double fd = (f_at(d + h, &unused) - f_at(d - h, &unused)) / (2 * h);
    // Table breakpoints: skip pairs whose θ or θ_imp is within the FD step of one.
    const Eigen::Vector3d r = s - (b + d * n);
    const double theta = std::acos(r.dot(a) / r.norm()) / kDeg;
    const double theta_imp = std::acos(-r.dot(m) / r.norm()) / kDeg;
    const double hstep = 18.33 / 511;
    if (std::abs(std::remainder(theta, hstep)) < 1e-3 * hstep || std::abs(std::remainder(theta_imp, 1.0)) < 1e-3)
      continue;
    EXPECT_NEAR(df, fd, 1e-5 * std::abs(f) + 1e-4 * std::abs(fd)) << trial;
    ++checked;
  }
  EXPECT_GT(checked, 500);
}

TEST(Deposition, UserTablesAreResampledAndRenormalised) {
  DepositionOptions opt;
  opt.opening_angle_deg = 20;
  opt.profile_csv = write_file("flat.csv", "theta_deg,h\n0,5\n20,5\n");
  opt.efficiency_csv = write_file("zeta.csv", "0,0.9\n45,0.9\n90,0.1\n");
  const DepositionModel model(opt);
  // A flat profile: H = 1/(2π(1 − cos γ)).
  const double expected = 1 / (2 * std::numbers::pi * (1 - std::cos(20 * kDeg)));
  EXPECT_NEAR(model.profile_h_per_sr()[100], expected, 1e-9 * expected);
  EXPECT_NEAR(model.profile_integral(), 1.0, 1e-12);
  EXPECT_NEAR(model.efficiency_zeta()[45], 0.9, 1e-12);
  EXPECT_NEAR(model.efficiency_zeta()[90], 0.1, 1e-12);
  EXPECT_NEAR(model.efficiency_zeta()[60], 0.9 - 0.8 * 15 / 45, 1e-12);
}

TEST(Deposition, RebuiltFromItsTablesIsTheSameModel) {
  DepositionOptions opt;
  opt.opening_angle_deg = 20;
  opt.flow_rate_mm3_per_s = 40;
  const DepositionModel a(opt);
  const DepositionModel b(a.opening_angle_deg(), a.flow_rate(), a.profile_h_per_sr(), a.efficiency_zeta());
  const double s[3] = {3, 1, 0}, m[3] = {0, 0.2, 0.98}, g[3] = {0, 0, 50}, ax[3] = {0, 0, -1};
  double da, db;
  EXPECT_DOUBLE_EQ(a.influence(s, m, g, ax, &da), b.influence(s, m, g, ax, &db));
  EXPECT_DOUBLE_EQ(da, db);
  EXPECT_THROW(DepositionModel(20, 40, std::vector<double>(10, 1.0), a.efficiency_zeta()), Error);
}

TEST(Deposition, BadTablesFailWithOneClearLine) {
  auto expect_input_error = [](const std::string& profile, const std::string& zeta, const std::string& needle) {
    DepositionOptions opt;
    opt.profile_csv = profile;
    opt.efficiency_csv = zeta;
    try {
      DepositionModel model(opt);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kInput);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    }
  };
  expect_input_error(write_file("dec.csv", "0,1\n10,1\n5,1\n"), "", "line 3");
  expect_input_error(write_file("neg.csv", "0,1\n10,-1\n"), "", "H must be >= 0");
  expect_input_error(write_file("text.csv", "theta,h\nzero,one\n"), "", "not a number");
  expect_input_error(write_file("zero.csv", "0,0\n18.33,0\n"), "", "zero over the whole cone");
  expect_input_error("", write_file("zbig.csv", "0,1.5\n90,0\n"), "zeta must lie in [0, 1]");
  expect_input_error(write_file("one.csv", "0,1\n"), "", "at least two rows");
}

TEST(Deposition, ABinaryTableIsQuotedShortAndPrintable) {
  // An image given as the efficiency table: the message quotes a clipped, printable excerpt of
  // the offending line, not kilobytes of raw bytes with line breaks and escapes in them.
  std::string bytes = "\x89PNG,\r\n\x1b[2J,";  // a "header", then a line that clears a terminal
  for (int i = 0; i < 4000; ++i) {
    const char c = static_cast<char>((i * 37 + 11) % 256);
    bytes.push_back(c == '\n' ? '\v' : c);  // carriage returns, form feeds, escapes: one long "line"
  }
  bytes += "\n";
  DepositionOptions opt;
  opt.efficiency_csv = write_file("image.csv", bytes);
  try {
    DepositionModel model(opt);
    ADD_FAILURE() << "a binary table was accepted";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_EQ(e.kind(), ErrorKind::kInput);
    EXPECT_NE(m.find("image.csv' line 2: not a number: '"), std::string::npos) << m;
    EXPECT_LT(m.size(), 250u) << m;
    for (const char c : m)
      EXPECT_TRUE(c >= ' ' && c < 127) << "byte " << static_cast<int>(static_cast<unsigned char>(c));
  }
}

TEST(Deposition, OptionsValidate) {
  std::string why;
  EXPECT_TRUE(DepositionOptions{}.validate(&why));
  DepositionOptions bad;
  bad.opening_angle_deg = 95;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("opening_angle_deg"), std::string::npos);
  bad = {};
  bad.profile_csv = "/nonexistent/profile.csv";
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("profile_csv"), std::string::npos);
}

}  // namespace
}  // namespace sprayplan
