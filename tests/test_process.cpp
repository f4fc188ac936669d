#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/process.h"
#include "sprayplan/quality.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

TEST(Process, FeedSolidsAndTransferEfficiencyGiveQ) {
  ProcessSettings p;
  p.feed_rate_ml_per_min = 12;
  p.solids_volume_fraction = 0.4;
  p.transfer_efficiency = 0.7;
  std::string why;
  ASSERT_TRUE(p.validate(&why)) << why;
  // 12 ml/min = 200 mm³/s of wet paint, 40 % solids, 70 % of it stays: 56 mm³/s, the paper's Q.
  EXPECT_NEAR(p.flow_rate_mm3_per_s(), 56.0, 1e-12);
  p.solids_volume_fraction = 45;  // percent instead of a fraction
  EXPECT_FALSE(p.validate(&why));
  EXPECT_NE(why.find("solids_volume_fraction"), std::string::npos);
  EXPECT_TRUE(ProcessSettings{}.validate(&why));
}

TEST(Process, ToleranceBandSharesAndMaskDeposit) {
  const Eigen::VectorXd a = (Eigen::VectorXd(6) << 1.0, 1.04, 0.9, 1.2, 0.002, 0.03).finished();
  const Eigen::VectorXd s = (Eigen::VectorXd(6) << 1, 1, 1, 1, 0, 0).finished();
  const std::vector<std::uint8_t> coated = {1, 1, 1, 1, 0, 0}, masked = {0, 0, 0, 0, 1, 1};
  const ToleranceBand b = tolerance_band(a, s, coated, 5, 2.0);
  EXPECT_DOUBLE_EQ(b.inside, 0.5);
  EXPECT_DOUBLE_EQ(b.above, 0.25);
  EXPECT_DOUBLE_EQ(b.below, 0.25);
  EXPECT_DOUBLE_EQ(b.area_mm2, 8.0);
  const MaskDeposit m = mask_deposit(a, masked, 10, 2.0);
  EXPECT_DOUBLE_EQ(m.mean_um, 16.0);
  EXPECT_DOUBLE_EQ(m.max_um, 30.0);
  EXPECT_DOUBLE_EQ(m.above_tolerance, 0.5);
  EXPECT_DOUBLE_EQ(m.volume_mm3, 0.064);
  EXPECT_DOUBLE_EQ(grams(1000, 1.5), 1.5);
}

TEST(Process, PlanReportsWhichInputsGaveQAndTheQualitySheet) {
  const std::string dir = test::scratch_dir("process_cli");
  write_ply(dir + "/plate.ply", test::grid_plane(80, 80, 5));
  const test::CliRun run = test::run_cli("plan " + dir + "/plate.ply -o " + dir +
                                             "/o --levels 2 --feed-rate 12 --solids 0.4 "
                                             "--transfer-efficiency 0.7 --tolerance 5 --density 1.4 -q",
                                         dir);
  ASSERT_EQ(run.status, 0) << run.err;
  const auto rep = nlohmann::json::parse(test::slurp(dir + "/o/report.json"));
  EXPECT_NEAR(rep["deposition"]["flow_rate_mm3_per_s"].get<double>(), 56.0, 1e-9);
  const auto& src = rep["deposition"]["flow_rate_source"];
  EXPECT_EQ(src["source"], "process settings");
  EXPECT_DOUBLE_EQ(src["feed_rate_ml_per_min"].get<double>(), 12.0);
  EXPECT_DOUBLE_EQ(src["solids_volume_fraction"].get<double>(), 0.4);
  const auto& q = rep["quality"];
  EXPECT_DOUBLE_EQ(q["tolerance_pct"].get<double>(), 5.0);
  const double in = q["samples"]["inside"], above = q["samples"]["above"], below = q["samples"]["below"];
  EXPECT_NEAR(in + above + below, 1.0, 1e-12);
  EXPECT_GT(in, 0.9);  // a plate's cover sits well inside ±5 % away from its edges
  const auto& mat = q["material"];
  const double sprayed = mat["sprayed_volume_mm3"], deposited = mat["deposited_volume_mm3"];
  EXPECT_NEAR(sprayed, 56.0 * rep["totals"]["spray_time_s"].get<double>(), 1e-6 * sprayed);
  EXPECT_NEAR(mat["deposited_g"].get<double>(), deposited * 1e-3 * 1.4, 1e-9);
  // About the target over the plate's area lands on it: 80 × 80 mm² × 1 mm.
  EXPECT_NEAR(deposited, 6400, 0.05 * 6400);

  const test::CliRun both =
      test::run_cli("plan " + dir + "/plate.ply -o " + dir + "/b --flow-rate 40 --feed-rate 12 --solids 0.4", dir);
  EXPECT_EQ(both.status, 2);
  EXPECT_EQ(both.err_lines(), 1);
  EXPECT_NE(both.err.find("give one"), std::string::npos);
  const test::CliRun no_solids = test::run_cli("plan " + dir + "/plate.ply -o " + dir + "/c --feed-rate 12", dir);
  EXPECT_EQ(no_solids.status, 2);
  EXPECT_NE(no_solids.err.find("--solids"), std::string::npos);
  const test::CliRun band = test::run_cli("plan " + dir + "/plate.ply -o " + dir + "/d --tolerance 150", dir);
  EXPECT_EQ(band.status, 2);
  EXPECT_NE(band.err.find("tolerance_pct"), std::string::npos);
}

TEST(Process, CalibrationFileSetsTheModel) {
  const std::string dir = test::scratch_dir("process_calibration");
  {
    std::ofstream p(dir + "/profile.csv");
    p << "theta_deg,h\n";
    for (int i = 0; i <= 300; ++i) p << 20.0 * i / 300 << "," << std::pow(1 - std::pow(i / 300.0, 2), 2) << "\n";
  }
  std::ofstream(dir + "/calibration.json")
      << R"({"flow_rate_mm3_per_s": 42.5, "opening_angle_deg": 20, "profile_csv": "profile.csv"})";
  write_ply(dir + "/plate.ply", test::grid_plane(60, 60, 5));
  const test::CliRun run =
      test::run_cli("plan " + dir + "/plate.ply -o " + dir + "/o --solver none --dense-factor 0 --calibration " + dir +
                        "/calibration.json -q",
                    dir);
  ASSERT_EQ(run.status, 0) << run.err;
  const auto rep = nlohmann::json::parse(test::slurp(dir + "/o/report.json"));
  EXPECT_DOUBLE_EQ(rep["deposition"]["flow_rate_mm3_per_s"].get<double>(), 42.5);
  EXPECT_DOUBLE_EQ(rep["deposition"]["opening_angle_deg"].get<double>(), 20.0);
  EXPECT_NE(rep["deposition"]["flow_rate_source"]["source"].get<std::string>().find("calibration"), std::string::npos);
  const test::CliRun clash = test::run_cli(
      "plan " + dir + "/plate.ply -o " + dir + "/x --flow-rate 3 --calibration " + dir + "/calibration.json", dir);
  EXPECT_EQ(clash.status, 2);
  EXPECT_EQ(clash.err_lines(), 1);
}

}  // namespace
}  // namespace sprayplan
