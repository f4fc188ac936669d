// SPEC §6's promise: anyone with the mesh, guns.csv and report.json can recompute every
// thickness. This test does so with its own reading of the files and its own, deliberately
// naive, model code (std::acos, brute-force occlusion in double precision, table look-up by
// search), and compares with samples.csv.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "cli_runner.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/planner.h"
#include "sprayplan/recompute.h"
#include "sprayplan/surface_query.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

std::vector<std::vector<double>> read_csv(const std::string& path, std::vector<std::string>& header) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  header.clear();
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) header.push_back(c);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) row.push_back(c.empty() ? 0.0 : std::stod(c));
    rows.push_back(row);
  }
  return rows;
}

size_t column(const std::vector<std::string>& header, const std::string& name) {
  return static_cast<size_t>(std::find(header.begin(), header.end(), name) - header.begin());
}

double table(const std::vector<double>& x, const std::vector<double>& y, double u) {
  if (u <= x.front()) return y.front();
  if (u >= x.back()) return y.back();
  size_t k = 0;
  while (x[k + 1] < u) ++k;
  return y[k] + (u - x[k]) / (x[k + 1] - x[k]) * (y[k + 1] - y[k]);
}

bool blocked(const Mesh& mesh, const Eigen::Vector3d& o, const Eigen::Vector3d& s, double tol) {
  const double len = (s - o).norm();
  const Eigen::Vector3d d = (s - o) / len;
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d v0 = mesh.corner(f, 0), e1 = mesh.corner(f, 1) - v0, e2 = mesh.corner(f, 2) - v0;
    const Eigen::Vector3d p = d.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-300) continue;
    const Eigen::Vector3d tv = o - v0;
    const double u = tv.dot(p) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = tv.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double t = e2.dot(q) / det;
    if (t > 0 && t < len - tol) return true;
  }
  return false;
}

/// Returns the share of samples whose recomputed thickness matches samples.csv.
double recompute(const std::string& mesh_path, const std::string& dir, double* worst_rel) {
  const nlohmann::json rep = nlohmann::json::parse(test::slurp(dir + "/report.json"));
  MeshLoadOptions lo;
  lo.flip = rep["parameters"]["flip"];
  lo.unit_scale = rep["parameters"]["unit_scale"];
  const Mesh mesh = load_mesh(mesh_path, lo);
  const double gamma = rep["deposition"]["opening_angle_deg"], q = rep["deposition"]["flow_rate_mm3_per_s"];
  const double tol = rep["visibility"]["hit_tolerance_mm"];
  const std::vector<double> th = rep["deposition"]["profile"]["theta_deg"],
                            h = rep["deposition"]["profile"]["h_per_sr"];
  const std::vector<double> im = rep["deposition"]["efficiency"]["impact_deg"],
                            z = rep["deposition"]["efficiency"]["zeta"];
  std::vector<std::string> gh, sh;
  const auto guns = read_csv(dir + "/guns.csv", gh);
  const auto samples = read_csv(dir + "/samples.csv", sh);
  const size_t bx = column(gh, "base_x"), nx = column(gh, "dir_x"), dc = column(gh, "distance_mm"),
               tc = column(gh, "time_s");
  const size_t sx = column(sh, "x"), mx = column(sh, "nx"), ac = column(sh, "thickness_mm");
  int match = 0;
  *worst_rel = 0;
  for (const auto& s : samples) {
    const Eigen::Vector3d p(s[sx], s[sx + 1], s[sx + 2]), m(s[mx], s[mx + 1], s[mx + 2]);
    double a = 0;
    for (const auto& g : guns) {
      const Eigen::Vector3d n(g[nx], g[nx + 1], g[nx + 2]);
      const Eigen::Vector3d gun = Eigen::Vector3d(g[bx], g[bx + 1], g[bx + 2]) + g[dc] * n;
      const Eigen::Vector3d r = p - gun;
      const double rho = r.norm();
      const double theta = std::acos(std::clamp(-r.dot(n) / rho, -1.0, 1.0)) * 180 / std::numbers::pi;
      const double cos_imp = -r.dot(m) / rho;
      if (theta > gamma || cos_imp <= 0) continue;
      if (blocked(mesh, gun, p, tol)) continue;
      const double imp = std::acos(std::min(1.0, cos_imp)) * 180 / std::numbers::pi;
      a += q * g[tc] * cos_imp * table(th, h, theta) * table(im, z, imp) / (rho * rho);
    }
    const double rel = std::abs(a - s[ac]) / std::max(s[ac], 1e-12);
    *worst_rel = std::max(*worst_rel, rel);
    match += rel < 1e-6 ? 1 : 0;
  }
  return static_cast<double>(match) / static_cast<double>(samples.size());
}

TEST(Recompute, PlaneFromMeshGunsAndReport) {
  const std::string dir = test::scratch_dir("recompute_plane");
  ASSERT_EQ(test::run_cli("generate plane --edge-length 10 -o " + dir + "/plane.ply", dir).status, 0);
  const test::CliRun r = test::run_cli("plan " + dir + "/plane.ply -o " + dir +
                                           "/out --sample-spacing 8 --gun-spacing 9 "
                                           "--levels 2 --max-iterations 30 --wls-rounds 1 --dense-factor 0 -q",
                                       dir);
  ASSERT_EQ(r.status, 0) << r.err;
  double worst = 0;
  EXPECT_EQ(recompute(dir + "/plane.ply", dir + "/out", &worst), 1.0) << "worst relative difference " << worst;
}

TEST(Recompute, UChannelWithOcclusionAndFlip) {
  // The channel written with its normals outward, coated inside through --flip: occlusion and
  // the flip both have to be read back from report.json.
  const std::string dir = test::scratch_dir("recompute_channel");
  Mesh channel = test::u_channel(30, 40, 60, 5);
  flip_orientation(channel);
  write_ply(dir + "/channel.ply", channel);
  const test::CliRun r =
      test::run_cli("plan " + dir + "/channel.ply --flip -o " + dir +
                        "/out --sample-spacing 6 "
                        "--gun-spacing 7 --levels 1 --max-iterations 20 --wls-rounds 0 --dense-factor 0 -q",
                    dir);
  ASSERT_EQ(r.status, 0) << r.err;
  double worst = 0;
  // Embree works in float: a pair grazing an occluder's edge may flip; allow one sample in 200.
  EXPECT_GE(recompute(dir + "/channel.ply", dir + "/out", &worst), 0.995) << "worst relative difference " << worst;
}

TEST(RecomputeCheck, TheRunsOwnCheckAgreesAndCatchesAWrongThickness) {
  // The overhang shades part of the plate: occlusion enters the check too.
  const Mesh m = test::with_overhang(test::grid_plane(120, 120, 5), 45);
  PlanOptions o;
  o.sample_spacing_mm = 6;
  o.gun_spacing_mm = 7;
  o.levels = 1;
  o.max_iterations = 20;
  o.wls_rounds = 0;
  o.dense_factor = 0;
  const PlanResult r = plan(m, o);
  EXPECT_EQ(r.recompute.points, 200);
  EXPECT_LT(r.recompute.max_abs_diff_over_target, 1e-6);
  const SurfaceQuery q(r.mesh);
  Eigen::VectorXd wrong = r.samples.thickness_mm;
  wrong[0] += 0.02 * r.samples.target_mm[0];  // sample 0 is always among the checked
  const RecomputeSummary s = recompute_check(q, *r.model, r.guns, r.samples.points.position, r.samples.points.normal,
                                             r.samples.target_mm, wrong);
  EXPECT_NEAR(s.max_abs_diff_over_target, 0.02, 1e-6);
  EXPECT_EQ(s.worst_point, 0);
}

}  // namespace
}  // namespace sprayplan
