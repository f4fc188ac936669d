// What a run says while it runs: the terminal line (phase words, level, iteration, objective,
// maximum error, the time left where it can be priced, the final figures), the log levels, and
// --json-progress's JSON lines; then the same through the command line, with the coordinator's
// journal lines (workers seen, patches assigned and done) from an in-process distributed run.
#include <gtest/gtest.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "cli_runner.h"
#include "progress.h"
#include "sprayplan/error.h"

namespace sprayplan::cli {
namespace {

using json = nlohmann::json;

std::string read_all(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  char b[4096];
  for (size_t n; (n = std::fread(b, 1, sizeof b, f)) > 0;) s.append(b, n);
  return s;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

struct Sinks {
  std::FILE* err = std::tmpfile();
  std::FILE* out = std::tmpfile();
  ~Sinks() { std::fclose(err), std::fclose(out); }
  ProgressOptions options(LogLevel level, bool as_json = false, bool terminal = false) const {
    ProgressOptions o;
    o.level = level, o.json = as_json, o.terminal = terminal, o.err = err, o.out = out;
    return o;
  }
};

TEST(Progress, TheLineSaysPhaseLevelIterationObjectiveAndError) {
  Sinks s;
  Progress p(s.options(LogLevel::kWarn));
  const std::string l = p.line({"level", 1, 3, 0, 5, 1.5e-3, 0.0123}, 12.3);
  EXPECT_EQ(l, "[  12.3 s] solving · level 2/3 · it 5 · Z 1.5000e-03 · max error 1.230 %");
  EXPECT_EQ(p.line({"wls", 2, 3, 2, 7, 1e-4, 0.001}, 1).find("weighted round 2 · level 3/3 · it 7"), 11u);
  EXPECT_EQ(p.line({"sampling", 0, 0, 0, 0, 0, 0}, 0.5), "[   0.5 s] sampling");
}

TEST(Progress, TheTimeLeftComesFromTheWorkDone) {
  Sinks s;
  Progress p(s.options(LogLevel::kWarn));
  // Patches: one of four done after 10 s -> three more take about 30 s.
  p({"patches", 0, 4, 0, 0, 0, 0});
  EXPECT_NE(p.line({"patches", 0, 4, 0, 1, 0, 0}, 10.0).find("1/4 · ≈ 30 s left"), std::string::npos)
      << p.line({"patches", 0, 4, 0, 1, 0, 0}, 10.0);
  // Levels: the coarsest took about 0.3 s for one unit of work; level 2 of 3 (2 units, half
  // of them still to do) and level 3 (4 units) are 5 units: about 1.5 s.
  Progress q(s.options(LogLevel::kWarn));
  q({"level", 0, 3, 0, 1, 1, 0.1});
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  q({"level", 1, 3, 0, 1, 1, 0.1});
  const std::string l = q.line({"level", 1, 3, 0, 2, 1, 0.1}, 1.0);
  EXPECT_TRUE(l.find("≈ 2 s left") != std::string::npos || l.find("≈ 3 s left") != std::string::npos) << l;
  // No estimate before a level has finished.
  Progress r(s.options(LogLevel::kWarn));
  r({"level", 0, 3, 0, 1, 1, 0.1});
  EXPECT_EQ(r.line({"level", 0, 3, 0, 2, 1, 0.1}, 1.0).find("left"), std::string::npos);
}

TEST(Progress, LogLevelsChooseTheLines) {
  const ProgressEvent assigned{"patch assigned", 0, 2, 0, 0, 0, 0, "patch 0 assigned to worker w1 (attempt 1)"};
  const ProgressEvent iteration{"level", 0, 2, 0, 3, 0.5, 0.02};
  for (LogLevel level : {LogLevel::kError, LogLevel::kWarn, LogLevel::kInfo, LogLevel::kDebug}) {
    Sinks s;
    {
      Progress p(s.options(level));
      p({"sampling", 0, 0, 0, 0, 0, 0});
      p(assigned);
      p(iteration);
      p.warn("something is thin");
      p.finish("42 guns", "\"guns\":42");
    }
    const std::string err = read_all(s.err);
    EXPECT_EQ(read_all(s.out), "");  // no JSON asked for
    const bool info = level >= LogLevel::kInfo, debug = level == LogLevel::kDebug;
    EXPECT_EQ(err.find("sprayplan: warning: something is thin\n") != std::string::npos, level >= LogLevel::kWarn)
        << err;
    EXPECT_EQ(err.find("sprayplan: info: patch 0 assigned to worker w1 (attempt 1)\n") != std::string::npos, info)
        << err;
    EXPECT_EQ(err.find("sprayplan: info: sampling (at ") != std::string::npos, info) << err;
    EXPECT_EQ(err.find("sprayplan: info: done: 42 guns\n") != std::string::npos, info) << err;
    EXPECT_EQ(err.find("sprayplan: debug: solving · level 1/2 · it 3") != std::string::npos, debug) << err;
    EXPECT_EQ(err.find('\033'), std::string::npos);  // not a terminal: no escape codes
  }
}

TEST(Progress, TheTerminalLineEndsWithTheFinalFigures) {
  Sinks s;
  {
    Progress p(s.options(LogLevel::kWarn, false, true));
    p({"level", 0, 1, 0, 1, 0.5, 0.02});
    p.finish("42 guns; interior mean 0.035 %", "");
  }
  const std::string err = read_all(s.err);
  EXPECT_NE(err.find("\r\033[K[   0.0 s] solving · level 1/1 · it 1"), std::string::npos) << err;
  EXPECT_NE(err.find("done: 42 guns; interior mean 0.035 %\n"), std::string::npos) << err;
  EXPECT_EQ(err.find("level level"), std::string::npos);
}

TEST(Progress, JsonProgressIsOneObjectALine) {
  Sinks s;
  {
    Progress p(s.options(LogLevel::kWarn, true));
    p({"sampling", 0, 0, 0, 0, 0, 0});
    p({"level", 0, 2, 0, 3, 0.5, 0.02});
    p({"patches", 0, 2, 0, 1, 0.1, 0, "patch 1 done by worker w2 in 0.50 s (1 of 2 done)"});
    p.warn("thin");
    p.finish("x", "\"guns\":42");
  }
  const std::vector<std::string> l = lines(read_all(s.out));
  ASSERT_EQ(l.size(), 5u);
  std::vector<json> j;
  j.reserve(l.size());
  for (const std::string& x : l) j.push_back(json::parse(x));
  EXPECT_EQ(j[0]["event"], "phase");
  EXPECT_EQ(j[0]["phase"], "sampling");
  EXPECT_EQ(j[1]["event"], "iteration");
  EXPECT_EQ(j[1]["iteration"], 3);
  EXPECT_DOUBLE_EQ(j[1]["objective"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j[1]["max_abs_rel_error"].get<double>(), 0.02);
  EXPECT_EQ(j[2]["event"], "info");
  EXPECT_EQ(j[2]["message"], "patch 1 done by worker w2 in 0.50 s (1 of 2 done)");
  EXPECT_EQ(j[3]["event"], "warning");
  EXPECT_EQ(j[4]["event"], "done");
  EXPECT_EQ(j[4]["guns"], 42);
}

TEST(Progress, UnknownLogLevelIsAUsageError) {
  EXPECT_EQ(parse_log_level("debug"), LogLevel::kDebug);
  EXPECT_THROW(parse_log_level("verbose"), Error);
}

class ProgressCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    ASSERT_EQ(test::run_cli("generate plane --edge-length 10 -o " + dir_ + "/plane.ply", dir_).status, 0);
  }
  std::string opts() const {
    return " --sample-spacing 8 --gun-spacing 9 --levels 2 --max-iterations 10 --wls-rounds 1 ";
  }
  std::string dir_;
};

TEST_F(ProgressCli, JsonProgressOnStdoutEndsWithTheFiguresOfTheReport) {
  const test::CliRun r =
      test::run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/p" + opts() + "--json-progress", dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  const std::vector<std::string> l = lines(r.out);
  ASSERT_GT(l.size(), 5u);
  int phases = 0, iterations = 0;
  json last;
  for (const std::string& x : l) {
    last = json::parse(x);  // throws (fails) on any line that is not JSON
    phases += last["event"] == "phase";
    iterations += last["event"] == "iteration";
  }
  EXPECT_GE(phases, 4);
  EXPECT_GE(iterations, 10);
  ASSERT_EQ(last["event"], "done");
  const json rep = json::parse(test::slurp(dir_ + "/p/report.json"));
  EXPECT_EQ(last["guns"], rep["counts"]["guns"]);
  EXPECT_DOUBLE_EQ(last["interior_mean_abs_rel_error"].get<double>(),
                   rep["stats"]["interior"]["mean_abs_rel_error"].get<double>());
  EXPECT_DOUBLE_EQ(last["spray_time_s"].get<double>(), rep["totals"]["spray_time_s"].get<double>());
}

TEST_F(ProgressCli, InfoLinesTellWorkersAndPatches) {
  const test::CliRun r = test::run_cli(
      "plan " + dir_ + "/plane.ply -o " + dir_ + "/d" + opts() + "--workers 2 --patches 2 --log-level info", dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* want : {"sprayplan: info: worker ", " seen\n", "sprayplan: info: patch 0 assigned to worker ",
                           "sprayplan: info: patch 1 assigned to worker ", "sprayplan: info: patch 0 done by worker ",
                           "sprayplan: info: patch 1 done by worker ", "(2 of 2 done)", "sprayplan: info: done: "})
    EXPECT_NE(r.err.find(want), std::string::npos) << want << "\n" << r.err;
  const test::CliRun quiet = test::run_cli(
      "plan " + dir_ + "/plane.ply -o " + dir_ + "/e" + opts() + "--workers 2 --patches 2 --log-level error", dir_);
  ASSERT_EQ(quiet.status, 0);
  EXPECT_EQ(quiet.err, "");
  EXPECT_EQ(test::run_cli("plan " + dir_ + "/plane.ply -o " + dir_ + "/f --log-level loud", dir_).status, 2);
}

}  // namespace
}  // namespace sprayplan::cli
