// A real part as a user brings it, end to end through the command line: a closed solid written
// inside out, a plate under a lip. The outputs must say where guns stand, what is unreachable,
// and warn in one line each.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_runner.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/surface_query.h"
#include "test_meshes.h"

namespace sprayplan {
namespace {

using test::run_cli;

std::vector<std::vector<std::string>> read_csv(const std::string& path, std::vector<std::string>* header) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::vector<std::string>> rows;
  auto split = [](const std::string& s) {
    std::vector<std::string> cells;
    std::stringstream ss(s);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    return cells;
  };
  std::getline(in, line);
  *header = split(line);
  while (std::getline(in, line))
    if (!line.empty()) rows.push_back(split(line));
  return rows;
}

size_t column(const std::vector<std::string>& header, const std::string& name) {
  for (size_t k = 0; k < header.size(); ++k)
    if (header[k] == name) return k;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

const char* kFast = " --sample-spacing 8 --gun-spacing 9 --levels 1 --max-iterations 15 --wls-rounds 0 ";

TEST(RealParts, AnInsideOutCubeIsCoatedOnTheOutsideWithEveryGunInFreeSpace) {
  const std::string dir = test::scratch_dir("RealPartsInsideOutCube");
  Mesh cube = test::welded(test::box({0, 0, 0}, {120, 120, 120}, 8));
  flip_orientation(cube);
  write_obj(dir + "/cube.obj", cube);
  const test::CliRun r = run_cli(std::string("plan ") + dir + "/cube.obj -o " + dir + "/o" + kFast, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json rep = nlohmann::json::parse(test::slurp(dir + "/o/report.json"));
  EXPECT_EQ(rep["orientation"]["closed_components"], 1);
  EXPECT_EQ(rep["orientation"]["turned_components"], 1);
  EXPECT_EQ(rep["orientation"]["flipped_faces"], cube.num_faces());
  EXPECT_EQ(rep["parameters"]["clearance_mm"], 15.0);
  EXPECT_EQ(rep["reachability"]["samples"]["unreachable"], 0);
  EXPECT_LT(rep["recomputation_check"]["max_abs_diff_over_target"].get<double>(), 1e-3);
  // Every gun stands outside the cube, at least the clearance away, inside its own interval.
  std::vector<std::string> h;
  const auto guns = read_csv(dir + "/o/guns.csv", &h);
  ASSERT_GT(guns.size(), 100u);
  const size_t gx = column(h, "gun_x"), lo = column(h, "distance_lo_mm"), hi = column(h, "distance_hi_mm"),
               d = column(h, "distance_mm");
  const SurfaceQuery q(cube);
  for (const auto& g : guns) {
    const Eigen::Vector3d p(std::stod(g[gx]), std::stod(g[gx + 1]), std::stod(g[gx + 2]));
    const bool inside = (p.array() > 0).all() && (p.array() < 120).all();
    EXPECT_FALSE(inside) << g[0];
    EXPECT_GE(q.distance(p, 100), 15 - 0.06) << g[0];
    EXPECT_LE(std::stod(g[lo]), std::stod(g[d]) + 1e-9);
    EXPECT_GE(std::stod(g[hi]), std::stod(g[d]) - 1e-9);
  }
  const auto samples = read_csv(dir + "/o/samples.csv", &h);
  const size_t reach = column(h, "reachable");
  for (const auto& s : samples) EXPECT_EQ(s[reach], "1");
  // The last line on stdout carries the final figures.
  EXPECT_NE(r.out.find("reachable interior mean"), std::string::npos) << r.out;

  // Kept as written, the winding says "coat the inside" (a tank, say): every gun then stands
  // inside the box, clear of its walls.
  const test::CliRun k =
      run_cli(std::string("plan ") + dir + "/cube.obj -o " + dir + "/k --keep-orientation" + kFast, dir);
  ASSERT_EQ(k.status, 0) << k.err;
  const auto inner = read_csv(dir + "/k/guns.csv", &h);
  ASSERT_GT(inner.size(), 10u);
  for (const auto& g : inner) {
    const Eigen::Vector3d p(std::stod(g[gx]), std::stod(g[gx + 1]), std::stod(g[gx + 2]));
    EXPECT_TRUE((p.array() > 15 - 0.06).all() && (p.array() < 105 + 0.06).all()) << g[0] << ": " << p.transpose();
  }
}

TEST(RealParts, AClosedBoxIsCoatedAtItsEdgesAsOnItsFaces) {
  // Each face continues past its edges in a strip of guns, and the smoothness stops at the
  // edges: without both, the edges of a box are where its errors are.
  const std::string dir = test::scratch_dir("RealPartsClosedBox");
  write_obj(dir + "/box.obj", test::welded(test::box({0, 0, 0}, {120, 120, 120}, 8)));
  const test::CliRun r = run_cli(std::string("plan ") + dir + "/box.obj -o " + dir + "/o" + kFast, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json rep = nlohmann::json::parse(test::slurp(dir + "/o/report.json"));
  EXPECT_EQ(rep["parameters"]["crease_strips"], true);
  EXPECT_EQ(rep["parameters"]["neighbour_angle_deg"], 40.0);
  EXPECT_GT(rep["counts"]["guns_on_strip"].get<int>(), 300);  // 12 edges × 2 sides × 120 mm, R wide
  EXPECT_LT(rep["stats"]["all"]["mean_abs_rel_error"].get<double>(), 0.007);
  EXPECT_LT(rep["stats"]["all"]["max_abs_rel_error"].get<double>(), 0.05);
  const test::CliRun old = run_cli(
      std::string("plan ") + dir + "/box.obj -o " + dir + "/old" + kFast + "--no-crease-strips --neighbour-angle 180",
      dir);
  ASSERT_EQ(old.status, 0) << old.err;
  const nlohmann::json before = nlohmann::json::parse(test::slurp(dir + "/old/report.json"));
  EXPECT_EQ(before["counts"]["guns_on_strip"], 0);
  EXPECT_GT(before["stats"]["all"]["max_abs_rel_error"].get<double>(), 0.10);
  EXPECT_GT(before["stats"]["all"]["mean_abs_rel_error"].get<double>(), 0.01);
}

TEST(RealParts, APoorCoverWarnsOnStderrAndInTheReport) {
  const std::string dir = test::scratch_dir("RealPartsWarnings");
  // A plate under a lip, no tilting: the lip's shadow is unreachable and guns are dropped.
  Mesh plate = test::grid_plane(200, 100, 5);
  Mesh lip = test::grid_plane(60, 100, 5);
  for (Index v = 0; v < lip.num_vertices(); ++v) lip.vertices(v, 0) += 30, lip.vertices(v, 2) = 40;
  write_obj(dir + "/lip.obj", test::joined(plate, lip));
  const test::CliRun r =
      run_cli(std::string("plan ") + dir + "/lip.obj -o " + dir + "/o --max-tilt 0 --warn-above 5" + kFast, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json rep = nlohmann::json::parse(test::slurp(dir + "/o/report.json"));
  std::vector<std::string> warnings = rep["warnings"];
  auto has = [&](const std::string& text) {
    for (const std::string& w : warnings)
      if (w.find(text) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(has("unreachable")) << rep["warnings"].dump();
  EXPECT_TRUE(has("guns of the finest level dropped")) << rep["warnings"].dump();
  EXPECT_TRUE(has("exceeds --warn-above 5 %")) << rep["warnings"].dump();
  // One stderr line a warning, the same text.
  for (const std::string& w : warnings) EXPECT_NE(r.err.find("warning: " + w), std::string::npos) << w;
  const double share = rep["reachability"]["samples"]["unreachable_area_share"];
  EXPECT_GT(share, 0.01);
  EXPECT_LT(share, 0.3);
  EXPECT_GT(rep["admissibility"]["finest_dropped"].get<int>(), 0);
  // The statistics count only reachable samples.
  EXPECT_EQ(rep["stats"]["all"]["count"].get<int>() + rep["reachability"]["samples"]["unreachable"].get<int>(),
            rep["counts"]["samples"].get<int>());
}

}  // namespace
}  // namespace sprayplan
