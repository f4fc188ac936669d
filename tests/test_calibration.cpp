#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "cli_runner.h"
#include "panels.h"
#include "sprayplan/calibration.h"
#include "sprayplan/calibration_report.h"
#include "sprayplan/error.h"
#include "sprayplan/planner.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

using test::model_with_profile;
using test::PanelSetup;
using test::profile_error_of_peak;
using test::synthetic_panel;

struct KnownProfile {
  const char* name;
  double gamma_deg;
  std::function<double(double)> shape;  // of u = θ/γ
};

std::vector<KnownProfile> known_profiles() {
  return {
      {"beta3", 18.33, [](double u) { return std::pow(1 - u * u, 2); }},
      {"flat_top", 22, [](double u) { return std::pow(1 - std::pow(u, 4), 2); }},
      {"gaussian", 15, [](double u) { return std::exp(-u * u / 0.2) * std::pow(1 - u * u, 2); }},
      {"hollow_cone", 25, [](double u) { return (0.35 + u * u) * std::pow(1 - u * u, 2); }},
  };
}

CalibrationOptions options_for(const PanelSetup& s) {
  CalibrationOptions o;
  o.distance_mm = s.distance_mm;
  o.speed_mm_per_s = s.speed_mm_per_s;
  o.time_s = s.time_s;
  return o;
}

TEST(Calibration, StripeRecoversKnownProfilesAndFlowAtOnePercentNoise) {
  const DepositionModel zeta;
  for (const KnownProfile& p : known_profiles()) {
    SCOPED_TRACE(p.name);
    const DepositionModel truth = model_with_profile(p.gamma_deg, 56, p.shape);
    PanelSetup s;
    s.centre_mm = 1.3;  // the gauge's origin is not the stripe's centre line
    const PanelMeasurements r = synthetic_panel(truth, PanelKind::kStripe, false, s);
    const CalibrationResult fit = calibrate(r, options_for(s), zeta);
    EXPECT_LT(profile_error_of_peak(fit, truth), 0.02);
    EXPECT_NEAR(fit.flow_rate_mm3_per_s / 56, 1.0, 0.01);
    EXPECT_NEAR(fit.centre_across_mm, 1.3, 0.1);
    // The residual is the noise and nothing else: 1 % of the peak, RMS.
    EXPECT_NEAR(fit.residual_rms_mm / fit.peak_mm, 0.01, 0.0025);
    EXPECT_LE(fit.opening_angle_lo_deg, fit.opening_angle_deg);
    EXPECT_GE(fit.opening_angle_hi_deg, fit.opening_angle_deg);
  }
}

TEST(Calibration, SpotRadialAndGridRecoverTheProfile) {
  const DepositionModel zeta;
  const KnownProfile p = known_profiles()[3];
  const DepositionModel truth = model_with_profile(p.gamma_deg, 40, p.shape);
  PanelSetup s;
  s.half_width_mm = 22;
  const PanelMeasurements radial = synthetic_panel(truth, PanelKind::kSpot, false, s);
  const CalibrationResult a = calibrate(radial, options_for(s), zeta);
  EXPECT_LT(profile_error_of_peak(a, truth), 0.02);
  EXPECT_NEAR(a.flow_rate_mm3_per_s / 40, 1.0, 0.01);

  s.spacing_mm = 1.0;
  s.centre_mm = -0.8;
  const PanelMeasurements grid = synthetic_panel(truth, PanelKind::kSpot, true, s);
  const CalibrationResult b = calibrate(grid, options_for(s), zeta);
  EXPECT_LT(profile_error_of_peak(b, truth), 0.02);
  EXPECT_NEAR(b.flow_rate_mm3_per_s / 40, 1.0, 0.01);
  EXPECT_NEAR(b.centre_across_mm, -0.8, 0.1);
  EXPECT_NEAR(b.centre_along_mm, -0.8, 0.1);
}

TEST(Calibration, GivenOpeningAngleIsKeptAndTheTableIsNormalised) {
  const DepositionModel zeta;
  const DepositionModel truth = model_with_profile(18.33, 56, known_profiles()[0].shape);
  PanelSetup s;
  CalibrationOptions o = options_for(s);
  o.opening_angle_deg = 18.33;
  const CalibrationResult fit = calibrate(synthetic_panel(truth, PanelKind::kStripe, false, s), o, zeta);
  EXPECT_FALSE(fit.opening_angle_fitted);
  EXPECT_DOUBLE_EQ(fit.opening_angle_deg, 18.33);
  EXPECT_NEAR(integrate_profile(fit.h_per_sr, 18.33 * std::numbers::pi / 180), 1.0, 1e-12);
  EXPECT_EQ(fit.h_per_sr.size(), 512u);
  EXPECT_DOUBLE_EQ(fit.h_per_sr.back(), 0.0);
  // A smooth edge: the last tenth of the table falls monotonically to zero.
  for (size_t i = 460; i + 1 < fit.h_per_sr.size(); ++i) EXPECT_GE(fit.h_per_sr[i], fit.h_per_sr[i + 1]);
}

TEST(Calibration, TheNoisyEdgeLeavesTheOpeningAngleUncertain) {
  // At 1 % noise the last degrees of a smooth profile carry almost no deposit: γ comes with a
  // range, and the range grows with the noise.
  const DepositionModel zeta;
  const DepositionModel truth = model_with_profile(18.33, 56, known_profiles()[0].shape);
  PanelSetup s;
  s.noise_of_peak = 0.002;
  const CalibrationResult quiet = calibrate(synthetic_panel(truth, PanelKind::kStripe, false, s), options_for(s), zeta);
  s.noise_of_peak = 0.03;
  const CalibrationResult noisy = calibrate(synthetic_panel(truth, PanelKind::kStripe, false, s), options_for(s), zeta);
  EXPECT_GT(noisy.opening_angle_hi_deg - noisy.opening_angle_lo_deg,
            quiet.opening_angle_hi_deg - quiet.opening_angle_lo_deg);
  EXPECT_LE(quiet.opening_angle_lo_deg, 18.33 + 0.5);
  EXPECT_GE(quiet.opening_angle_hi_deg, 18.33 - 0.5);
}

TEST(Calibration, RoundTripTheFittedModelPredictsThePanel) {
  // Fit, then let the planner's model with the fitted table spray the same stripe: it must
  // reproduce the noise-free panel to well within the gauge noise.
  const DepositionModel zeta;
  const KnownProfile p = known_profiles()[1];
  const DepositionModel truth = model_with_profile(p.gamma_deg, 56, p.shape);
  PanelSetup s;
  Eigen::VectorXd exact;
  const PanelMeasurements r = synthetic_panel(truth, PanelKind::kStripe, false, s, &exact);
  const CalibrationResult fit = calibrate(r, options_for(s), zeta);
  const DepositionModel fitted(fit.opening_angle_deg, fit.flow_rate_mm3_per_s, fit.h_per_sr, zeta.efficiency_zeta());
  PanelSetup clean = s;
  clean.noise_of_peak = 0;
  const PanelMeasurements again = synthetic_panel(fitted, PanelKind::kStripe, false, clean);
  const double rms = std::sqrt((again.thickness_mm - exact).squaredNorm() / exact.size());
  EXPECT_LT(rms / exact.maxCoeff(), 0.004);
  EXPECT_LT((again.thickness_mm - exact).cwiseAbs().maxCoeff() / exact.maxCoeff(), 0.01);
}

TEST(Calibration, RoundTripPlanWithTheFittedProfileCoatsAsTheRealGunDoes) {
  // The plant's view: calibrate from a stripe, plan a flat panel with the fitted table, then
  // spray that plan with the real gun (the true profile): the thickness the plan predicted is
  // what the panel gets.
  const DepositionModel zeta;
  const KnownProfile p = known_profiles()[3];
  const DepositionModel truth = model_with_profile(p.gamma_deg, 56, p.shape);
  PanelSetup s;
  const PanelMeasurements r = synthetic_panel(truth, PanelKind::kStripe, false, s);
  const CalibrationOptions o = options_for(s);
  const CalibrationResult fit = calibrate(r, o, zeta);
  const std::string dir = test::scratch_dir("calibration_round_trip");
  write_calibration(dir, r, o, zeta, fit, {"synthetic", "test", ""});

  PlanOptions plan_opt;
  plan_opt.deposition.profile_csv = dir + "/profile.csv";
  plan_opt.deposition.opening_angle_deg = fit.opening_angle_deg;
  plan_opt.deposition.flow_rate_mm3_per_s = fit.flow_rate_mm3_per_s;
  plan_opt.dense_factor = 0;
  plan_opt.levels = 2;
  const Mesh plate = test::grid_plane(80, 80, 5);
  const PlanResult planned = plan(plate, plan_opt);
  // The table as written is the table as used: the model reads back the fitted values.
  EXPECT_NEAR(planned.model->profile_h_per_sr()[100], fit.h_per_sr[100], 1e-9 * fit.h_per_sr[100]);

  PlanOptions real = plan_opt;
  real.deposition = DepositionOptions{};
  const std::string truth_csv = dir + "/true_profile.csv";
  {
    std::ofstream out(truth_csv);
    out << "theta_deg,h\n";
    for (size_t i = 0; i < truth.profile_h_per_sr().size(); ++i)
      out << truth.profile_theta_deg()[i] << "," << truth.profile_h_per_sr()[i] << "\n";
  }
  real.deposition.profile_csv = truth_csv;
  real.deposition.opening_angle_deg = p.gamma_deg;
  real.deposition.flow_rate_mm3_per_s = 56;
  const PlanResult sprayed = evaluate(plate, planned.guns, planned.on_strip, real);
  ASSERT_EQ(sprayed.samples.thickness_mm.size(), planned.samples.thickness_mm.size());
  double worst = 0;
  for (Index i = 0; i < planned.samples.points.size(); ++i)
    if (planned.samples.interior[i])
      worst = std::max(worst, std::abs(sprayed.samples.thickness_mm[i] - planned.samples.thickness_mm[i]));
  EXPECT_LT(worst, 0.01);  // mm, against a 1 mm target
  EXPECT_LT(sprayed.samples.inner.mean_abs_rel_error, 0.005);
}

TEST(Calibration, CommandWritesWhatProfileCsvReadsAndRefusesBadInput) {
  const DepositionModel truth = model_with_profile(18.33, 56, known_profiles()[0].shape);
  PanelSetup s;
  s.spacing_mm = 0.25;
  const PanelMeasurements r = synthetic_panel(truth, PanelKind::kStripe, false, s);
  const std::string dir = test::scratch_dir("calibrate_cli");
  {
    std::ofstream out(dir + "/stripe.csv");
    out << "y_mm,thickness_um\n";
    for (Index i = 0; i < r.size(); ++i) out << r.across_mm[i] << "," << 1e3 * r.thickness_mm[i] << "\n";
  }
  const test::CliRun ok =
      test::run_cli("calibrate --stripe " + dir + "/stripe.csv --distance 40 --speed 200 -o " + dir + "/cal", dir);
  ASSERT_EQ(ok.status, 0) << ok.err;
  const std::string json = test::slurp(dir + "/cal/calibration.json");
  EXPECT_NE(json.find("\"flow_rate_mm3_per_s\""), std::string::npos);
  EXPECT_NE(json.find("\"not_identified\""), std::string::npos);
  EXPECT_NE(test::slurp(dir + "/cal/calibration.svg").find("<polyline"), std::string::npos);
  DepositionOptions d;
  d.profile_csv = dir + "/cal/profile.csv";
  EXPECT_NO_THROW(DepositionModel{d});

  const test::CliRun no_speed =
      test::run_cli("calibrate --stripe " + dir + "/stripe.csv --distance 40 -o " + dir + "/cal2", dir);
  EXPECT_EQ(no_speed.status, 2);
  EXPECT_EQ(no_speed.err_lines(), 1);
  EXPECT_NE(no_speed.err.find("speed_mm_per_s"), std::string::npos);
  std::ofstream(dir + "/bad.csv") << "y_mm,thickness_um\n1,2\nx,3\n";
  const test::CliRun bad =
      test::run_cli("calibrate --stripe " + dir + "/bad.csv --distance 40 --speed 100 -o " + dir + "/cal3", dir);
  EXPECT_EQ(bad.status, 3);
  EXPECT_EQ(bad.err_lines(), 1);
  EXPECT_NE(bad.err.find("line 3"), std::string::npos);
}

TEST(Calibration, BadReadingsAndOptionsGiveOneClearError) {
  const DepositionModel zeta;
  PanelMeasurements few;
  few.kind = PanelKind::kStripe;
  few.across_mm = Eigen::VectorXd::LinSpaced(5, -2, 2);
  few.thickness_mm = Eigen::VectorXd::Constant(5, 0.01);
  CalibrationOptions o;
  o.distance_mm = 40;
  o.speed_mm_per_s = 100;
  try {
    calibrate(few, o, zeta);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInput);
    EXPECT_NE(std::string(e.what()).find("5 readings"), std::string::npos);
  }
  o.speed_mm_per_s = 0;
  std::string why;
  EXPECT_FALSE(o.validate(PanelKind::kStripe, &why));
  EXPECT_NE(why.find("speed_mm_per_s"), std::string::npos);
  EXPECT_TRUE((CalibrationOptions{40, 100, 0}).validate(PanelKind::kStripe, &why));
}

}  // namespace
}  // namespace sprayplan
