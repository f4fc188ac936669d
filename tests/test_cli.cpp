// The command-line contract of SPEC §7: exit statuses 0/2/3/4 and one clear line per failure.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "sprayplan/options_json.h"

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
  std::string fast() const {
    return " --sample-spacing 8 --gun-spacing 9 --levels 1 --max-iterations 10 --wls-rounds 0 -q ";
  }
  std::string dir_;
};

TEST_F(Cli, UsageErrorsExitTwo) {
  expect_failure(run_cli("", dir_), 2, "subcommand");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --no-such-option", dir_), 2, "no-such-option");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply", dir_), 2, "output");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --sample-spacing -1", dir_), 2,
                 "sample_spacing_mm");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --sample-spacing abc", dir_), 2,
                 "sample-spacing");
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
  EXPECT_NE(report.find("\"cd\": 3"), std::string::npos);    // the file applies
  EXPECT_NE(report.find("\"gun_spacing_mm\": 9"), std::string::npos);
}

TEST_F(Cli, ARunRepeatsFromItsReportsParameters) {
  // Options away from their defaults, then the parameters of report.json as --config alone:
  // the same guns, to the bit, and the same parameters. Locally and cut into patches.
  const std::string opts =
      " -q --sample-spacing 8 --gun-spacing 9 --levels 1 --max-iterations 12 --wls-rounds 1 --wls-iterations 6"
      " --seed 5 --cd 4 --ct 6 --no-crease-guns --keep-orientation --distance-min 31 --distance-max 66"
      " --clearance 10 --neighbour-angle 35 --turk-iterations 20 --dense-factor 1.5 --tolerance 8"
      " --extend-boundary 12 --flow-rate 60 --opening-angle 19 --solver gauss-newton --cg-iterations 9";
  for (const std::string cut : {"", " --workers 2 --patches 2 --overlap 2 --global-iterations 5"}) {
    const std::string first = dir_ + "/first", second = dir_ + "/second";
    const test::CliRun a = run_cli("plan " + dir_ + "/plane.ply -o " + first + opts + cut, dir_);
    ASSERT_EQ(a.status, 0) << a.err;
    const auto parameters = nlohmann::ordered_json::parse(test::slurp(first + "/report.json"))["parameters"];
    EXPECT_EQ(parameters["crease_guns"], false);
    EXPECT_EQ(parameters["orient"], false);
    EXPECT_EQ(parameters.contains("overlap"), !cut.empty());
    write(dir_ + "/repeat.json", parameters.dump(2));
    const test::CliRun b =
        run_cli("plan " + dir_ + "/plane.ply -o " + second + " -q --config " + dir_ + "/repeat.json", dir_);
    ASSERT_EQ(b.status, 0) << b.err;
    EXPECT_EQ(nlohmann::ordered_json::parse(test::slurp(second + "/report.json"))["parameters"], parameters) << cut;
    const std::string guns = test::slurp(first + "/guns.csv");
    EXPECT_GT(guns.size(), 1000u);
    EXPECT_EQ(test::slurp(second + "/guns.csv"), guns) << cut;
  }
}

TEST_F(Cli, EveryParameterThatAnOptionSetsIsAnOptionOfPlan) {
  const test::CliRun help = run_cli("plan --help", dir_);
  ASSERT_EQ(help.status, 0) << help.err;
  for (const OptionKey& k : option_keys()) {
    if (k.flag.empty()) continue;
    EXPECT_NE(help.out.find("--" + std::string(k.flag)), std::string::npos) << k.key << " -> --" << k.flag;
  }
}

TEST_F(Cli, ConfigFlagsThatSetFalseSetFalse) {
  // "no-crease-guns": true is --no-crease-guns: crease_guns false (CLI11 turns a flag's value).
  write(dir_ + "/flags.json", R"({"no-crease-guns": true, "keep-orientation": true, "crease-directions": false})");
  const test::CliRun r =
      run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o" + fast() + "--config " + dir_ + "/flags.json", dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto p = nlohmann::ordered_json::parse(test::slurp(dir_ + "/o/report.json"))["parameters"];
  EXPECT_EQ(p["crease_guns"], false);
  EXPECT_EQ(p["orient"], false);
  EXPECT_EQ(p["crease_directions"], false);
  EXPECT_EQ(p["crease_strips"], true);
  // report.json's spelling: a key no option of plan takes is refused, one that is only recorded
  // is passed over.
  write(dir_ + "/keys.json", R"({"gun_spacing_mm": 9, "profile_samples": 512, "file_units": "mm"})");
  const test::CliRun k =
      run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/k" + fast() + "--config " + dir_ + "/keys.json", dir_);
  EXPECT_EQ(k.status, 0) << k.err;
  write(dir_ + "/workers.json", R"({"workers": 2})");
  expect_failure(run_cli("evaluate " + dir_ + "/plane.ply --guns " + dir_ + "/o/guns.csv -o " + dir_ +
                             "/e -q --config " + dir_ + "/workers.json",
                         dir_),
                 2, "workers");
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
  const test::CliRun e = run_cli(
      "evaluate " + dir_ + "/plane.ply --guns " + dir_ + "/p/guns.csv -o " + dir_ + "/e --sample-spacing 8 -q", dir_);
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
  // Passive OpenMP waiting unless the user chose (the binary starts itself again to get it).
  const test::CliRun unset = run_cli("--version", dir_, "unset OMP_WAIT_POLICY;");
  EXPECT_NE(unset.out.find("OpenMP threads wait: passive"), std::string::npos) << unset.out;
  const test::CliRun chosen = run_cli("--version", dir_, "OMP_WAIT_POLICY=active");
  EXPECT_NE(chosen.out.find("OpenMP threads wait: active"), std::string::npos) << chosen.out;
  for (const char* shape : {"cylinder", "sphere", "saddle", "interior-cylinder", "interior-sphere", "hill"}) {
    const test::CliRun g =
        run_cli(std::string("generate ") + shape + " --edge-length 10 -o " + dir_ + "/" + shape + ".ply", dir_);
    EXPECT_EQ(g.status, 0) << shape << g.err;
  }
  EXPECT_NE(test::slurp(dir_ + "/hill.ply").find("target_mm"), std::string::npos);
}

TEST_F(Cli, GenerateHatAndRibLipTakeTheirOptions) {
  const test::CliRun h = run_cli(
      "generate hat --edge-length 10 --wall-height 40 --draft 10 --fillet-radius 8 -o " + dir_ + "/hat.ply", dir_);
  ASSERT_EQ(h.status, 0) << h.err;
  EXPECT_NE(h.out.find("hat"), std::string::npos) << h.out;
  const test::CliRun r =
      run_cli("generate rib-lip --edge-length 10 --wall-height 30 --lip-height 15 -o " + dir_ + "/rib-lip.ply", dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  // A 20 mm wall cannot hold two 15 mm fillets; the message names the field.
  expect_failure(run_cli("generate hat --wall-height 20 --fillet-radius 15 -o " + dir_ + "/x.ply", dir_), 2,
                 "fillet_radius_mm");
  expect_failure(run_cli("generate hat --draft 60 -o " + dir_ + "/x.ply", dir_), 2, "draft_deg");
  expect_failure(run_cli("generate rib-lip --lip-height 0 -o " + dir_ + "/x.ply", dir_), 2, "lip_height_mm");
  expect_failure(run_cli("generate rib-lip --wall-height -3 -o " + dir_ + "/x.ply", dir_), 2, "wall_height_mm");
}

// ---- input sanity: every refusal one line with its status, never a signal, hang or exit 1 ----

std::string square_obj(double side) {
  const std::string a = std::to_string(side);
  return "v 0 0 0\nv " + a + " 0 0\nv " + a + " " + a + " 0\nv 0 " + a + " 0\nf 1 2 3\nf 1 3 4\n";
}

/// Temporaries AtomicFile left in `dir` (".NAME.PID.tmp").
int temporaries(const std::string& dir) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    n += name.front() == '.' && name.size() > 4 && name.substr(name.size() - 4) == ".tmp";
  }
  return n;
}

TEST_F(Cli, PartsWithoutSamplesAreRefusedUpFront) {
  write(dir_ + "/tiny.obj", square_obj(2.9));
  const std::string o = " -o " + dir_ + "/o -q";
  for (const char* solver : {"lbfgsb", "none"})
    expect_failure(run_cli("plan " + dir_ + "/tiny.obj" + o + " --solver " + solver, dir_), 3,
                   "too small for the sample spacing: 8.41 mm² at --sample-spacing 4.2 mm gives about 0 samples");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply" + o + " --sample-spacing 300", dir_), 3,
                 "40000 mm² at --sample-spacing 300 mm gives about 0 samples");
  write(dir_ + "/guns.csv", "id,base_x,base_y,base_z,dir_x,dir_y,dir_z,distance_mm,time_s\n0,1,1,0,0,0,1,50,0.5\n");
  expect_failure(run_cli("evaluate " + dir_ + "/tiny.obj --guns " + dir_ + "/guns.csv" + o, dir_), 3, "too small");
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/o/report.json"));
  // A 25 mm plate has samples enough but is smaller than one footprint: planned, with a warning.
  write(dir_ + "/small.obj", square_obj(25));
  const test::CliRun r = run_cli("plan " + dir_ + "/small.obj -o " + dir_ +
                                     "/s --sample-spacing 4.2 --gun-spacing 4.7 "
                                     "--levels 1 --max-iterations 10 --wls-rounds 0",
                                 dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("warning: the part is 25 mm across, less than one spray footprint (2R = 32.3 mm)"),
            std::string::npos)
      << r.err;
  EXPECT_NE(test::slurp(dir_ + "/s/report.json").find("less than one spray footprint"), std::string::npos);
}

TEST_F(Cli, UnitsConvertLikeTheUnitScaleAndRefuseBoth) {
  write(dir_ + "/mm.obj", square_obj(250));
  write(dir_ + "/m.obj", square_obj(0.25));
  write(dir_ + "/cm.obj", square_obj(25));
  ASSERT_EQ(run_cli("plan " + dir_ + "/mm.obj -o " + dir_ + "/mm" + fast(), dir_).status, 0);
  const test::CliRun m = run_cli("plan " + dir_ + "/m.obj -o " + dir_ + "/m --units m" + fast(), dir_);
  ASSERT_EQ(m.status, 0) << m.err;
  const test::CliRun cm = run_cli("plan " + dir_ + "/cm.obj -o " + dir_ + "/cm --units cm" + fast(), dir_);
  ASSERT_EQ(cm.status, 0) << cm.err;
  // Same part, same samples and coating, whichever unit the file was in.
  EXPECT_EQ(test::slurp(dir_ + "/mm/samples.csv"), test::slurp(dir_ + "/m/samples.csv"));
  EXPECT_EQ(test::slurp(dir_ + "/mm/samples.csv"), test::slurp(dir_ + "/cm/samples.csv"));
  EXPECT_NE(test::slurp(dir_ + "/m/report.json").find("\"unit_scale\": 1000"), std::string::npos);
  EXPECT_NE(test::slurp(dir_ + "/cm/report.json").find("\"unit_scale\": 10"), std::string::npos);
  // --units mm is the identity and combines with a factor; a real unit and a factor is refused.
  ASSERT_EQ(run_cli("plan " + dir_ + "/m.obj -o " + dir_ + "/f --units mm --unit-scale 1000" + fast(), dir_).status, 0);
  EXPECT_EQ(test::slurp(dir_ + "/mm/samples.csv"), test::slurp(dir_ + "/f/samples.csv"));
  expect_failure(run_cli("plan " + dir_ + "/m.obj -o " + dir_ + "/x --units m --unit-scale 1000" + fast(), dir_), 2,
                 "--units m and --unit-scale 1000 both convert the file's lengths");
  expect_failure(run_cli("evaluate " + dir_ + "/m.obj --guns x.csv -o " + dir_ + "/x --units ft -q", dir_), 2,
                 "--units must be mm, cm, m or in, got 'ft'");
  write(dir_ + "/units.json", R"({"units": "yd"})");
  expect_failure(run_cli("plan " + dir_ + "/m.obj -o " + dir_ + "/x -q --config " + dir_ + "/units.json", dir_), 2,
                 "'yd'");
  EXPECT_NE(run_cli("coordinator --help", dir_).out.find("--units"), std::string::npos);
  // Without --units the metre file is a 0.25 mm speck: the warning says what to do, then the
  // refusal follows.
  const test::CliRun speck = run_cli("plan " + dir_ + "/m.obj -o " + dir_ + "/x", dir_);
  EXPECT_EQ(speck.status, 3) << speck.err;
  EXPECT_NE(speck.err.find("warning: the part is only 0.25 mm across: the file is probably not in mm; if it is in "
                           "metres use --units m (250 mm)"),
            std::string::npos)
      << speck.err;
  EXPECT_EQ(speck.err_lines(), 2) << speck.err;
}

TEST_F(Cli, AbsurdGunsAreRefusedNamingRowAndColumn) {
  const std::string head = "id,base_x,base_y,base_z,dir_x,dir_y,dir_z,distance_mm,time_s\n0,100,100,0,0,0,1,50,0.5\n";
  const std::string e = " -o " + dir_ + "/o --sample-spacing 8 -q";
  auto refused = [&](const std::string& row, const std::string& needle) {
    write(dir_ + "/guns.csv", head + row + "\n");
    expect_failure(run_cli("evaluate " + dir_ + "/plane.ply --guns " + dir_ + "/guns.csv" + e, dir_), 3, needle);
  };
  // 1e19 mm away made Embree abort (SIGABRT) on an assertion.
  refused("1,100,100,0,0,0,1,1e19,0.5", "line 3: distance_mm must be at most 1e5 mm (100 m), got 1e19");
  refused("1,1e8,100,0,0,0,1,50,0.5", "line 3: base_x 1e8 mm is farther than 1e7 mm (10 km) from the origin");
  refused("1,100,100,-3e7,0,0,1,50,0.5", "line 3: base_z -3e7 mm");
  refused("1,100,nan,0,0,0,1,50,0.5", "line 3: base_y is not finite");
  refused("1,100,100,0,0,0,1,50,inf", "line 3: time_s is not finite");
  refused("1,100,100,0,0,0,1,50,-2", "line 3: time_s must be >= 0");
  // A gun 100 m away is odd but simulated.
  write(dir_ + "/guns.csv", head + "1,100,100,0,0,0,1,1e5,0.5\n");
  const test::CliRun far = run_cli("evaluate " + dir_ + "/plane.ply --guns " + dir_ + "/guns.csv" + e, dir_);
  EXPECT_EQ(far.status, 0) << far.err;
  // Thousands of them each see every point: refused when that cannot fit (here under a 1.5 GB
  // address-space limit: 2000 guns × 40,000 dense points).
  std::string many = head;
  for (int j = 1; j <= 2000; ++j) many += std::to_string(j) + ",100,100,0,0,0,1,1e5,0.1\n";
  write(dir_ + "/guns.csv", many);
  expect_failure(run_cli("evaluate " + dir_ + "/plane.ply --guns " + dir_ + "/guns.csv -o " + dir_ +
                             "/o --sample-spacing 8 --dense-factor 8 -q",
                         dir_, "ulimit -v 1500000;"),
                 4, "evaluating the 2001 guns (up to 100000 mm away) would need about");
}

TEST_F(Cli, DeeplyNestedConfigIsAUsageError) {
  // 200,000 levels overflowed the stack (SIGSEGV) in the recursive dump and destruction.
  write(dir_ + "/deep.json", "{\"seed\": " + std::string(200000, '[') + std::string(200000, ']') + "}");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o -q --config " + dir_ + "/deep.json", dir_), 2,
                 "nests objects or arrays more than 8 deep");
  std::string objects;
  for (int i = 0; i < 100000; ++i) objects += "{\"a\": ";
  write(dir_ + "/objects.json", objects + "1" + std::string(100000, '}'));
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o -q --config " + dir_ + "/objects.json", dir_),
                 2, "more than 8 deep");
  // A value that is an array of arrays is still named, briefly.
  write(dir_ + "/nested.json", R"({"seed": [[1, 2], [3, 4]]})");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o -q --config " + dir_ + "/nested.json", dir_), 2,
                 "key 'seed': the value must be a string, number or boolean, got [1,2]");
}

TEST_F(Cli, RunsThatCannotFitAreRefusedUpFront) {
  const std::string o = " -o " + dir_ + "/o -q";
  const std::string plane = "plan " + dir_ + "/plane.ply";
  // Counts beyond a 32-bit index (was: exit 1, "internal error: vector::_M_default_append").
  expect_failure(run_cli(plane + o + " --sample-spacing 0.001", dir_), 2, "--sample-spacing makes 4e10 samples");
  expect_failure(run_cli(plane + o + " --extend-boundary 1e6", dir_), 2,
                 "extend_boundary_mm must be finite and at most 10 R = 161.508 mm");
  // Terabytes: refused before anything is allocated, naming the estimate and the option.
  const test::CliRun big = run_cli(plane + o + " --sample-spacing 0.01", dir_);
  expect_failure(big, 4, "of memory (estimated: 4e8 samples");
  EXPECT_NE(big.err.find("raise --sample-spacing (0.01 mm)"), std::string::npos) << big.err;
  // The 88° cone (was: 7.6 GB, then the OOM killer) under a 3 GB address-space limit.
  const test::CliRun wide = run_cli(plane + o + " --opening-angle 88 --levels 1", dir_, "ulimit -v 3000000;");
  expect_failure(wide, 4, "--opening-angle 88 and --distance-max 65 put about");
  EXPECT_NE(wide.err.find("(the address-space limit (ulimit -v) less what is in use)"), std::string::npos) << wide.err;
  // A coordinate bit-flipped to 1e11 mm (was: bad_alloc inside OpenMP, SIGABRT after minutes).
  std::string ply = test::slurp(dir_ + "/plane.ply");
  const double far = 1e11;
  std::memcpy(&ply[ply.find("end_header\n") + 11 + 24 * 100 + 16], &far, 8);
  write(dir_ + "/flipped.ply", ply);
  expect_failure(run_cli("plan " + dir_ + "/flipped.ply" + o, dir_), 3, "vertex 100 (numbered from 0)");
}

TEST_F(Cli, AbsurdThreadCountsAreUsageErrors) {
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --threads 10000" + fast(), dir_), 2,
                 "--threads must lie in [0, ");
  expect_failure(run_cli("worker --domain 7 --threads 10000 -q", dir_), 2, "--threads must lie in [0, ");
  EXPECT_EQ(run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --threads 4" + fast(), dir_).status, 0);
}

TEST_F(Cli, BinaryTablesAreQuotedBriefly) {
  std::string bytes = "\x89PNG,\r\n\x1b[2J,";
  for (int i = 0; i < 3000; ++i)
    bytes.push_back(static_cast<char>(i % 7 == 0 ? '\r' : (i * 37) % 256 == '\n' ? 'x' : (i * 37) % 256));
  write(dir_ + "/image.csv", bytes + "\n");
  const test::CliRun r =
      run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/o --efficiency-csv " + dir_ + "/image.csv" + fast(), dir_);
  expect_failure(r, 3, "image.csv' line 2: not a number");
  EXPECT_LT(r.err.size(), 300u) << r.err;
}

TEST_F(Cli, OutputsAreReplacedTogetherOrNotAtAll) {
  // A good run, whose files must survive the failed runs below byte for byte.
  const std::string out = dir_ + "/o";
  ASSERT_EQ(run_cli("plan " + dir_ + "/plane.ply -o " + out + fast(), dir_).status, 0);
  std::map<std::string, std::string> before;
  for (const char* f : {"guns.csv", "samples.csv", "coating.ply", "report.json"})
    before[f] = test::slurp(out + "/" + f);
  const std::string again = "plan " + dir_ + "/plane.ply -o " + out + " --seed 5" + fast();
  // A full disk (the file-size limit, SIGXFSZ ignored so that write() fails with EFBIG): the
  // first file cannot be written; nothing is replaced and no temporary is left.
  expect_failure(run_cli(again, dir_, "trap '' XFSZ; ulimit -f 40;"), 4, "guns.csv': File too large");
  for (const auto& [f, text] : before) EXPECT_EQ(test::slurp(out + "/" + f), text) << f;
  EXPECT_EQ(temporaries(out), 0);
  // The last file's target is a folder: found before any file is replaced.
  const std::string other = dir_ + "/p";
  std::filesystem::create_directories(other + "/report.json");
  expect_failure(run_cli("plan " + dir_ + "/plane.ply -o " + other + fast(), dir_), 4,
                 "report.json': it is a directory");
  EXPECT_FALSE(std::filesystem::exists(other + "/guns.csv"));
  EXPECT_EQ(temporaries(other), 0);
  // A folder this user cannot write to (as root, run as nobody: root writes anywhere).
  const std::string locked = dir_ + "/locked";
  std::filesystem::create_directories(locked);
  std::filesystem::permissions(locked, std::filesystem::perms::owner_read | std::filesystem::perms::owner_exec |
                                           std::filesystem::perms::group_read | std::filesystem::perms::group_exec |
                                           std::filesystem::perms::others_read | std::filesystem::perms::others_exec);
  const std::string as_nobody = geteuid() == 0 ? "setpriv --reuid=65534 --regid=65534 --clear-groups" : "";
  const test::CliRun denied = run_cli("plan " + dir_ + "/plane.ply -o " + locked + fast(), dir_, as_nobody);
  expect_failure(denied, 4, "Permission denied");
  EXPECT_EQ(temporaries(locked), 0);
  EXPECT_TRUE(std::filesystem::is_empty(locked));
}

}  // namespace
}  // namespace sprayplan
