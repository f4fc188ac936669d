// The command-line contract of SPEC §7: exit statuses 0/2/3/4 and one clear line per failure.
#include <gtest/gtest.h>

#include <fstream>

#include "cli_runner.h"

namespace sprayplan {
namespace {

using test::run_cli;
using test::scratch_dir;

void write(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

/// One line on stderr, naming `needle`, with the given status.
void expect_failure(const test::CliRun& r, int status, const std::string& needle) {
  EXPECT_EQ(r.status, status) << r.err;
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    // A small, coarse plane: the runs stay well under a second.
    const test::CliRun g = run_cli("generate plane --edge-length 10 -o " + dir_ + "/plane.ply", dir_);
    ASSERT_EQ(g.status, 0) << g.err;
  }
  std::string fast() const { return " --sample-spacing 8 --gun-spacing 9 --levels 1 --max-iterations 10 --wls-rounds 0 -q "; }
  std::string dir_;
};

TEST_F(Cli, UsageErrorsExitTwo) {
  expect_failure(run_cli("", dir_), 2, "subcommand");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --no-such-option", dir_), 2, "no-such-option");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply", dir_), 2, "output");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --sample-spacing -1", dir_), 2, "sample_spacing_mm");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --sample-spacing abc", dir_), 2, "sample-spacing");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --solver newton", dir_), 2, "--solver");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --levels 6", dir_), 2, "footprint radius");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --visibility gpu", dir_), 2, "visibility");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --profile-csv /nonexistent.csv", dir_), 2,
                 "profile_csv");
  expect_failure(run_cli("generate teapot -o " + dir_ + "/t.ply", dir_), 2, "teapot");
  expect_failure(run_cli("generate plane -o " + dir_ + "/t.xyz", dir_), 2, "extension");
}

TEST_F(Cli, ConfigFileKeysAreLongOptionsAndTheCommandLineWins) {
  write(dir_ + "/bad.json", R"({"gun-spacing": 9, "no-such-key": 1})");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --config " + dir_ + "/bad.json", dir_), 2,
                 "no-such-key");
  write(dir_ + "/broken.json", "{ not json");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --config " + dir_ + "/broken.json", dir_), 2,
                 "JSON");
  write(dir_ + "/good.json", R"({"sample-spacing": 8, "gun-spacing": 9, "levels": 1, "max-iterations": 5,
                                 "wls-rounds": 0, "seed": 7, "cd": 3})");
  const test::CliRun r =
      run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o -q --config " + dir_ + "/good.json --seed 9", dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string report = test::slurp(dir_ + "/o/report.json");
  EXPECT_NE(report.find("\"seed\": 9"), std::string::npos);  // the command line wins
  EXPECT_NE(report.find("\"cd\": 3"), std::string::npos);  // the file applies
  EXPECT_NE(report.find("\"gun_spacing_mm\": 9"), std::string::npos);
}

TEST_F(Cli, BadWorkpiecesExitThree) {
  const std::string o = " -o " + dir_ + "/o" + fast();
  expect_failure(run_cli("plan " + dir_ + "/missing.stl" + o, dir_), 3, "missing.stl");
  write(dir_ + "/empty.stl", "");
  expect_failure(run_cli("plan " + dir_ + "/empty.stl" + o, dir_), 3, "empty");
  std::string stl(84, '\0');
  stl[80] = 12;  // 12 triangles promised, none there
  write(dir_ + "/truncated.stl", stl + std::string(60, '\1'));
  expect_failure(run_cli("plan " + dir_ + "/truncated.stl" + o, dir_), 3, "truncated");
  std::string noise;
  for (int i = 0; i < 4000; ++i) noise.push_back(static_cast<char>((i * 7919) % 251));
  write(dir_ + "/noise.obj", noise);
  expect_failure(run_cli("plan " + dir_ + "/noise.obj" + o, dir_), 3, "noise.obj");
  write(dir_ + "/letter.ply", "Dear customer,\nthis is not a mesh.\n");
  expect_failure(run_cli("plan " + dir_ + "/letter.ply" + o, dir_), 3, "letter.ply");
  write(dir_ + "/nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n");
  expect_failure(run_cli("plan " + dir_ + "/nan.obj" + o, dir_), 3, "non-finite");
}

TEST_F(Cli, BadTablesExitThree) {
  const std::string o = " -o " + dir_ + "/o" + fast();
  write(dir_ + "/profile.csv", "theta_deg,h\n0,1\n10,x\n");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply" + o + "--profile-csv " + dir_ + "/profile.csv", dir_), 3,
                 "profile.csv");
  write(dir_ + "/guns.csv", "id,base_x,base_y,base_z,dir_x,dir_y,dir_z,distance_mm,time_s\n0,0,0,0,0,0,1,50,abc\n");
  const std::string e = " -o " + dir_ + "/o --sample-spacing 8 -q";
  expect_failure(run_cli("evaluate " + dir_ + "/plane.ply --guns " + dir_ + "/guns.csv" + e, dir_), 3, "line 2");
  write(dir_ + "/noheader.csv", "1,2,3\n");
  expect_failure(run_cli("evaluate " + dir_ + "/plane.ply --guns " + dir_ + "/noheader.csv" + e, dir_), 3,
                 "missing column");
}

TEST_F(Cli, UnwritableOutputExitsFour) {
  write(dir_ + "/file", "x");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/file/out" + fast(), dir_), 4, "cannot");
}

TEST_F(Cli, PlanThenEvaluateReproducesTheCoating) {
  const test::CliRun p = run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/p" + fast(), dir_);
  ASSERT_EQ(p.status, 0) << p.err;
  EXPECT_EQ(p.err, "");  // quiet
  for (const char* f : {"guns.csv", "samples.csv", "report.json", "coating.ply"})
    EXPECT_TRUE(std::filesystem::exists(dir_ + "/p/" + f)) << f;
  const test::CliRun e = run_cli("evaluate " + dir_ + "/plane.ply --guns " + dir_ + "/p/guns.csv -o " + dir_ +
                                     "/e --sample-spacing 8 -q",
                                 dir_);
  ASSERT_EQ(e.status, 0) << e.err;
  // Same samples (same seed and spacing), same guns: the same thickness, digit for digit.
  EXPECT_EQ(test::slurp(dir_ + "/p/samples.csv"), test::slurp(dir_ + "/e/samples.csv"));
}

TEST_F(Cli, TheCoverDoesNotDependOnTheThreadCount) {
  const std::string opts = " --sample-spacing 8 --gun-spacing 9 --levels 2 --max-iterations 40 --wls-rounds 1 -q";
  ASSERT_EQ(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/t1 --threads 1" + opts, dir_).status, 0);
  ASSERT_EQ(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/t2 --threads 2" + opts, dir_).status, 0);
  EXPECT_EQ(test::slurp(dir_ + "/t1/guns.csv"), test::slurp(dir_ + "/t2/guns.csv"));
  EXPECT_EQ(test::slurp(dir_ + "/t1/samples.csv"), test::slurp(dir_ + "/t2/samples.csv"));
}

TEST_F(Cli, VersionAndGenerate) {
  const test::CliRun v = run_cli("--version", dir_);
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.out.find("sprayplan"), std::string::npos);
  for (const char* shape : {"cylinder", "sphere", "saddle", "interior-cylinder", "interior-sphere", "hill"}) {
    const test::CliRun g = run_cli(std::string("generate ") + shape + " --edge-length 10 -o " + dir_ + "/" + shape + ".ply", dir_);
    EXPECT_EQ(g.status, 0) << shape << g.err;
  }
  EXPECT_NE(test::slurp(dir_ + "/hill.ply").find("target_mm"), std::string::npos);
}

}  // namespace
}  // namespace sprayplan
