// The output contract of SPEC §6, for `plan` and `evaluate`: the file names, the CSV headers
// (exact prefixes), report.json's keys with their units (a profile normalised over steradians,
// the efficiency table at 1° steps, statistics as fractions, counts that match the files),
// coating.ply's vertex properties, and the parameters that make a run repeatable.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_runner.h"

namespace sprayplan {
namespace {

using json = nlohmann::json;

size_t csv_rows(const std::string& path, std::string* header) {
  std::ifstream in(path);
  std::getline(in, *header);
  size_t n = 0;
  for (std::string l; std::getline(in, l);) n += !l.empty();
  return n;
}

void check_contract(const std::string& out, double target_mm, double d_min, double d_max) {
  SCOPED_TRACE(out);
  for (const char* f : {"guns.csv", "samples.csv", "report.json", "coating.ply", "dense.csv", "report.html"})
    ASSERT_TRUE(std::filesystem::exists(out + "/" + f)) << f;
  std::string gh, sh;
  const size_t guns = csv_rows(out + "/guns.csv", &gh), samples = csv_rows(out + "/samples.csv", &sh);
  EXPECT_EQ(gh.rfind("id,base_x,base_y,base_z,dir_x,dir_y,dir_z,distance_mm,time_s,gun_x,gun_y,gun_z", 0), 0u) << gh;
  EXPECT_EQ(sh.rfind("id,x,y,z,nx,ny,nz,target_mm,thickness_mm,rel_error", 0), 0u) << sh;

  const json r = json::parse(test::slurp(out + "/report.json"));
  EXPECT_EQ(r["units"], "mm");
  const json& dep = r["deposition"];
  const double gamma = dep["opening_angle_deg"].get<double>();
  EXPECT_NEAR(gamma, 18.33, 1e-12);
  EXPECT_GT(dep["flow_rate_mm3_per_s"].get<double>(), 0);
  const std::vector<double> th = dep["profile"]["theta_deg"], h = dep["profile"]["h_per_sr"];
  ASSERT_EQ(th.size(), h.size());
  ASSERT_GE(th.size(), 256u);
  EXPECT_DOUBLE_EQ(th.front(), 0);
  EXPECT_NEAR(th.back(), gamma, 1e-9);
  // h in 1/sr: 2π ∫ H(θ) sin θ dθ over the cone is 1 (θ in radians).
  double integral = 0;
  for (size_t k = 1; k < th.size(); ++k) {
    const double a = th[k - 1] * M_PI / 180, b = th[k] * M_PI / 180;
    integral += 0.5 * (h[k - 1] * std::sin(a) + h[k] * std::sin(b)) * (b - a);
  }
  EXPECT_NEAR(2 * M_PI * integral, 1, 1e-3);
  const std::vector<double> imp = dep["efficiency"]["impact_deg"], zeta = dep["efficiency"]["zeta"];
  ASSERT_EQ(imp.size(), 91u);
  ASSERT_EQ(zeta.size(), 91u);
  for (size_t k = 0; k < imp.size(); ++k) EXPECT_DOUBLE_EQ(imp[k], static_cast<double>(k));
  for (double z : zeta) EXPECT_TRUE(z >= 0 && z <= 1);
  for (const char* set : {"all", "interior"}) {
    const json& s = r["stats"][set];
    for (const char* k : {"mean_abs_rel_error", "max_abs_rel_error", "p95_abs_rel_error"}) {
      const double v = s[k].get<double>();
      EXPECT_TRUE(v >= 0 && v < 1) << set << "." << k << " = " << v << " is not a fraction";
    }
    EXPECT_LE(s["mean_abs_rel_error"].get<double>(), s["p95_abs_rel_error"].get<double>());
    EXPECT_LE(s["p95_abs_rel_error"].get<double>(), s["max_abs_rel_error"].get<double>());
    EXPECT_TRUE(s["count"].is_number_integer());
  }
  EXPECT_EQ(r["counts"]["samples"].get<size_t>(), samples);
  EXPECT_EQ(r["counts"]["guns"].get<size_t>(), guns);
  EXPECT_EQ(r["counts"]["triangles"].get<long>(), r["workpiece"]["triangles"].get<long>());
  ASSERT_TRUE(r["timings_s"].is_object());
  for (const auto& [k, v] : r["timings_s"].items()) EXPECT_TRUE(v.is_number() && v.get<double>() >= 0) << k;
  // The peak resident memory when each phase ended: a process of this size holds some MiB, and
  // no phase's figure can exceed the process's own peak.
  // The far pairs' count and shares (coating.h FarDeposit): fractions, over no more pairs than
  // the visible ones.
  ASSERT_TRUE(r["far_pairs"].is_object());
  EXPECT_DOUBLE_EQ(r["far_pairs"]["beyond_mm"].get<double>(), 2 * d_max);
  const json& far = r["far_pairs"]["samples"];
  EXPECT_LE(far["pairs"].get<std::int64_t>(), r["counts"]["visible_pairs"].get<std::int64_t>());
  for (const char* k : {"share_of_pairs", "share_of_deposit"})
    EXPECT_TRUE(far[k].get<double>() >= 0 && far[k].get<double>() <= 1) << k;
  ASSERT_TRUE(r["peak_resident_mib"].is_object());
  const double process_mib = r["peak_resident_mib"]["process"].get<double>();
  EXPECT_GT(process_mib, 1);
  EXPECT_TRUE(r["peak_resident_mib"].contains("sampling"));
  for (const auto& [k, v] : r["peak_resident_mib"].items()) {
    EXPECT_GT(v.get<double>(), 1) << k;
    EXPECT_LE(v.get<double>(), process_mib) << k;
  }
  EXPECT_TRUE(r["objective_history"].is_array());
  const json& p = r["parameters"];
  for (const char* k : {"target_mm", "distance_min_mm", "distance_max_mm", "sample_spacing_mm", "gun_spacing_mm",
                        "levels", "cd", "ct", "solver", "visibility", "seed", "flip", "unit_scale"})
    EXPECT_TRUE(p.contains(k)) << "parameters." << k;
  EXPECT_DOUBLE_EQ(p["target_mm"].get<double>(), target_mm);
  EXPECT_DOUBLE_EQ(p["distance_min_mm"].get<double>(), d_min);
  EXPECT_DOUBLE_EQ(p["distance_max_mm"].get<double>(), d_max);

  // coating.ply: the vertex properties of §6, in a PLY header.
  std::ifstream ply(out + "/coating.ply", std::ios::binary);
  std::string line, header;
  while (std::getline(ply, line) && line != "end_header") header += line + "\n";
  EXPECT_EQ(header.rfind("ply\n", 0), 0u);
  for (const char* prop : {"property double thickness_mm", "property double target_mm", "property double rel_error",
                           "property uchar red", "property uchar green", "property uchar blue"})
    EXPECT_NE(header.find(prop), std::string::npos) << prop;
}

TEST(OutputContract, PlanAndEvaluateWriteSpecSection6) {
  const std::string dir = test::scratch_dir("OutputContract");
  ASSERT_EQ(test::run_cli("generate plane --edge-length 10 -o " + dir + "/plane.ply", dir).status, 0);
  const std::string o =
      " --sample-spacing 8 --gun-spacing 9 --levels 1 --max-iterations 10 --wls-rounds 0 -q"
      " --target 0.8 --distance-min 30 --distance-max 60";
  const test::CliRun plan = test::run_cli("plan " + dir + "/plane.ply -o " + dir + "/p" + o, dir);
  ASSERT_EQ(plan.status, 0) << plan.err;
  check_contract(dir + "/p", 0.8, 30, 60);
  const test::CliRun eval = test::run_cli("evaluate " + dir + "/plane.ply --guns " + dir + "/p/guns.csv -o " + dir +
                                              "/e --sample-spacing 8 -q --target 0.8"
                                              " --distance-min 30 --distance-max 60",
                                          dir);
  ASSERT_EQ(eval.status, 0) << eval.err;
  check_contract(dir + "/e", 0.8, 30, 60);
  // Distances in guns.csv are mm within the planning range.
  std::ifstream g(dir + "/p/guns.csv");
  std::string l;
  std::getline(g, l);
  int n = 0;
  while (std::getline(g, l)) {
    std::stringstream ss(l);
    std::vector<double> c;
    for (std::string cell; std::getline(ss, cell, ',');) c.push_back(std::stod(cell));
    EXPECT_GE(c[7], 30 - 1e-9);
    EXPECT_LE(c[7], 60 + 1e-9);
    ++n;
  }
  EXPECT_GT(n, 100);
}

}  // namespace
}  // namespace sprayplan
