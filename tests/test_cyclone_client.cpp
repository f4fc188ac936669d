// The second vendor (issue 9): sprayplan-cyclone-client, on Eclipse Cyclone DDS, submits a job to
// `sprayplan serve` (Fast DDS) and writes its outputs from the result topic, lists the service's
// jobs and cancels them. Processes on the private domain 210 (218: a domain with no service),
// each with its vendor's localhost-only set-up; CTest runs these
// (CycloneClient.*) as one entry in a loopback-only network namespace (run_in_netns.sh).
// Built only where Cyclone is (cyclone/CMakeLists.txt defines SPRAYPLAN_CYCLONE_CLIENT).
#ifdef SPRAYPLAN_CYCLONE_CLIENT
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "child_process.h"
#include "cli_runner.h"

namespace sprayplan {
namespace {

using test::Process;
namespace fs = std::filesystem;

class CycloneClient : public ::testing::Test {
 protected:
  static constexpr int kDomain = 210;
  void SetUp() override {
    dir_ = test::scratch_dir(std::string("cyclone-") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    ASSERT_EQ(test::run_cli("generate plane --edge-length 5 -o " + dir_ + "/plane.ply", dir_).status, 0);
  }
  void TearDown() override {
    procs_.clear();
    if (fs::exists("/usr/bin/fastdds")) (void)std::system("fastdds shm clean >/dev/null 2>&1");
  }
  Process& keep(std::unique_ptr<Process> p) {
    procs_.push_back(std::move(p));
    return *procs_.back();
  }
  std::unique_ptr<Process> cyclone_submit(const std::string& id, int patches, const nlohmann::json& options) {
    return test::start_program(
        SPRAYPLAN_CYCLONE_CLIENT,
        {"submit", dir_ + "/plane.ply", "--domain", std::to_string(kDomain), "-o", dir_ + "/out-" + id, "--patches",
         std::to_string(patches), "--options", options.dump(), "--job-id", id, "--timeout", "90"},
        dir_ + "/cyclone-" + id + ".log");
  }
  std::string log(const std::string& name) const { return test::slurp(dir_ + "/" + name + ".log"); }

  std::string dir_;
  std::vector<std::unique_ptr<Process>> procs_;
};

TEST_F(CycloneClient, ItsJobGivesTheGunsOfTheSameJobSubmittedWithSprayplanSubmit) {
  Process& serve = keep(
      test::start({"serve", "--domain", std::to_string(kDomain), "--state-dir", dir_ + "/state"}, dir_ + "/serve.log"));
  keep(test::start(
      {"worker", "--domain", std::to_string(kDomain), "--id", "w1", "--threads", "1", "--idle-exit", "120", "-q"},
      dir_ + "/w1.log"));
  // The Service tests' small job, as --config's JSON (numbers, where `submit` sends its command
  // line's strings).
  const nlohmann::json options{{"sample-spacing", 6},  {"gun-spacing", 6}, {"levels", 2},
                               {"max-iterations", 60}, {"wls-rounds", 1},  {"wls-iterations", 30},
                               {"dense-factor", 0}};
  auto c = cyclone_submit("cyc", 2, options);
  ASSERT_EQ(c->wait(90), 0) << log("cyclone-cyc") << log("serve");
  const std::string client_log = log("cyclone-cyc");
  EXPECT_NE(client_log.find("RUNNING"), std::string::npos) << client_log;  // it followed the job's progress
  EXPECT_NE(client_log.find("wrote"), std::string::npos) << client_log;

  auto s = test::start({"submit",
                        dir_ + "/plane.ply",
                        "--domain",
                        std::to_string(kDomain),
                        "-o",
                        dir_ + "/out-fast",
                        "--job-id",
                        "fast",
                        "-q",
                        "--timeout",
                        "90",
                        "--wait",
                        "--sample-spacing",
                        "6",
                        "--gun-spacing",
                        "6",
                        "--levels",
                        "2",
                        "--max-iterations",
                        "60",
                        "--wls-rounds",
                        "1",
                        "--wls-iterations",
                        "30",
                        "--dense-factor",
                        "0",
                        "--patches",
                        "2"},
                       dir_ + "/submit-fast.log");
  ASSERT_EQ(s->wait(90), 0) << log("submit-fast") << log("serve");

  // Bit for bit: the Cyclone client's guns.csv, the service's own copy, and sprayplan submit's.
  const std::string cyc = test::slurp(dir_ + "/out-cyc/guns.csv");
  const std::string fast = test::slurp(dir_ + "/out-fast/guns.csv");
  ASSERT_GT(std::count(cyc.begin(), cyc.end(), '\n'), 10) << cyc;  // a header and guns
  EXPECT_EQ(cyc, test::slurp(dir_ + "/state/jobs/cyc/guns.csv"));
  EXPECT_EQ(cyc, fast);
  // report.json from the result topic: the job as the service ran it, with the client's options.
  const auto rc = nlohmann::json::parse(test::slurp(dir_ + "/out-cyc/report.json"));
  const auto rf = nlohmann::json::parse(test::slurp(dir_ + "/out-fast/report.json"));
  EXPECT_EQ(rc["distribution"]["patches"], 2);
  EXPECT_EQ(rc["parameters"], rf["parameters"]);
  EXPECT_EQ(rc["stats"], rf["stats"]);
  // The job's content hash (job_key = id~hash of the workpiece and options as the service read
  // them): the two clients sent the same job, not merely one with the same result.
  const std::string kc = rc["distribution"]["job_key"], kf = rf["distribution"]["job_key"];
  EXPECT_EQ(kc.substr(kc.find('~')), kf.substr(kf.find('~')));

  // A bad request from Cyclone: FAILED with the service's one line, exit 2, and the service goes on.
  auto bad = cyclone_submit("bad", 5000, options);
  EXPECT_EQ(bad->wait(60), 2) << log("cyclone-bad");
  EXPECT_NE(log("cyclone-bad").find("bad request"), std::string::npos) << log("cyclone-bad");

  // deploy/README.md's example in C, on the configuration file a plant would name.
  ::setenv("CYCLONEDDS_URI", "file://" SPRAYPLAN_SOURCE_DIR "/deploy/profiles/cyclone-localhost.xml", 1);
  auto ex = test::start_program(SPRAYPLAN_CYCLONE_EXAMPLE, {std::to_string(kDomain), "example", options.dump()},
                                dir_ + "/example.log");
  ::unsetenv("CYCLONEDDS_URI");
  ASSERT_EQ(ex->wait(90), 0) << log("example") << log("serve");
  // Its stdout (the log) holds the result's guns.csv: the service's copy of the job.
  const std::string guns = test::slurp(dir_ + "/state/jobs/example/guns.csv");
  ASSERT_GT(std::count(guns.begin(), guns.end(), '\n'), 10) << guns;
  EXPECT_NE(log("example").find(guns), std::string::npos) << log("example");

  ::kill(serve.pid, SIGTERM);
  EXPECT_EQ(serve.wait(20), 0) << log("serve");
}

// jobs and cancel over Cyclone, on the set-up of Service.CancelTakesAQueuedJob...: a service
// with no worker, so the first job runs (waiting for one) and the second stays queued.
TEST_F(CycloneClient, JobsListsWhatSprayplanJobsListsAndCancelStopsAQueuedAndARunningJob) {
  const std::string d = std::to_string(kDomain);
  keep(test::start({"serve", "--domain", d, "--state-dir", dir_ + "/state", "--worker-wait", "100"},
                   dir_ + "/serve.log"));
  for (const std::string id : {"running", "queued"}) {
    auto s = test::start({"submit", dir_ + "/plane.ply", "--domain", d, "-o", dir_ + "/out-" + id, "--job-id", id, "-q",
                          "--timeout", "60", "--patches", "2", "--sample-spacing", "6", "--gun-spacing", "6"},
                         dir_ + "/submit-" + id + ".log");
    ASSERT_EQ(s->wait(60), 0) << log("submit-" + id);
  }
  auto cyclone = [&](const std::string& args) { return test::run_program(SPRAYPLAN_CYCLONE_CLIENT, args, dir_); };
  auto parse = [](const std::string& out) {
    std::map<std::string, nlohmann::json> jobs;
    std::istringstream in(out);
    for (std::string line; std::getline(in, line);) {
      const nlohmann::json j = nlohmann::json::parse(line);
      jobs[j.at("job_id")] = j;
    }
    return jobs;
  };
  const auto t0 = std::chrono::steady_clock::now();
  std::map<std::string, nlohmann::json> listed;
  bool running = false;
  while (!running && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30)) {
    const test::CliRun r = cyclone("jobs --json --domain " + d);
    ASSERT_EQ(r.status, 0) << r.err;
    listed = parse(r.out);
    running = listed.count("running") && listed.at("running")["state"] == "RUNNING" &&
              listed.at("running")["phase"] == "patches";
  }
  ASSERT_TRUE(running) << log("serve");
  ASSERT_EQ(listed.count("queued"), 1u);
  EXPECT_EQ(listed.at("queued")["state"], "QUEUED");
  EXPECT_EQ(listed.at("queued")["queue_position"], 0);
  EXPECT_EQ(listed.at("running")["patches_done"], 0);
  EXPECT_EQ(listed.at("running")["patches_total"], 2);
  // The same listing as sprayplan jobs: the same jobs, keys and values (the running job's eta
  // and objective stay put while no worker comes).
  const test::CliRun fast = test::run_cli("jobs --json --domain " + d, dir_);
  ASSERT_EQ(fast.status, 0) << fast.err;
  EXPECT_EQ(parse(fast.out), listed) << fast.out;
  const test::CliRun table = cyclone("jobs --domain " + d);
  const test::CliRun fast_table = test::run_cli("jobs --domain " + d, dir_);
  ASSERT_EQ(table.status, 0) << table.err;
  EXPECT_EQ(table.out, fast_table.out);

  test::CliRun c = cyclone("cancel queued --domain " + d);
  EXPECT_EQ(c.status, 0) << c.err;
  EXPECT_NE(c.out.find("job queued: CANCELLED: cancelled while queued"), std::string::npos) << c.out;
  c = cyclone("cancel running --domain " + d);
  EXPECT_EQ(c.status, 0) << c.err;
  EXPECT_NE(c.out.find("job running: CANCELLED: cancelled while running"), std::string::npos) << c.out;
  // As the Fast DDS client sees it.
  listed = parse(test::run_cli("jobs --json --domain " + d, dir_).out);
  EXPECT_EQ(listed.at("running")["state"], "CANCELLED");
  EXPECT_EQ(listed.at("queued")["state"], "CANCELLED");
  // A job the service does not know gets no answer: exit 4 with one line.
  c = cyclone("cancel nosuchjob --timeout 1 --domain " + d);
  EXPECT_EQ(c.status, 4);
  EXPECT_NE(c.err.find("did not confirm the cancel of job nosuchjob"), std::string::npos) << c.err;
  // No service on another domain: exit 4.
  c = cyclone("jobs --domain 218 --wait 0.5");
  EXPECT_EQ(c.status, 4);
  EXPECT_NE(c.err.find("no service on domain 218"), std::string::npos) << c.err;
}

}  // namespace
}  // namespace sprayplan
#endif
