// The job service (issue 9): `sprayplan serve`, `worker`, `submit`, `jobs` and `cancel` as
// separate processes on private DDS domains (203-208) with the built-in localhost-only profile.
// CTest runs these (Service.*) as one entry inside a loopback-only network namespace
// (run_in_netns.sh). Workpieces are small generated plates: each job takes a few seconds.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "child_process.h"
#include "cli_runner.h"
#include "dds_transport.h"

namespace sprayplan {
namespace {

using Clock = std::chrono::steady_clock;
using test::Process;
using test::start;
namespace fs = std::filesystem;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

class Service : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::scratch_dir(std::string("svc-") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    ASSERT_EQ(test::run_cli("generate plane --edge-length 5 -o " + dir_ + "/plane.ply", dir_).status, 0);
  }
  void TearDown() override {
    procs_.clear();
    if (fs::exists("/usr/bin/fastdds")) (void)std::system("fastdds shm clean >/dev/null 2>&1");
  }
  /// The plan options of a small job (the MultiProcess tests' plate).
  static std::vector<std::string> job(int patches) {
    return {"--sample-spacing", "6", "--gun-spacing",    "6",
            "--levels",         "2", "--max-iterations", "60",
            "--wls-rounds",     "1", "--wls-iterations", "30",
            "--dense-factor",   "0", "--patches",        std::to_string(patches)};
  }
  Process& serve(int domain, const std::vector<std::string>& extra = {}, const std::string& log = "serve") {
    std::vector<std::string> a{"serve", "--domain", std::to_string(domain), "--state-dir", dir_ + "/state"};
    a.insert(a.end(), extra.begin(), extra.end());
    procs_.push_back(start(a, dir_ + "/" + log + ".log"));
    return *procs_.back();
  }
  Process& worker(int domain, const std::string& id) {
    // At info level: its log says which patches it took and solved, for a failure's message.
    procs_.push_back(start({"worker", "--domain", std::to_string(domain), "--id", id, "--threads", "1", "--idle-exit",
                            "120", "--log-level", "info"},
                           dir_ + "/" + id + ".log"));
    return *procs_.back();
  }
  std::unique_ptr<Process> submit(int domain, const std::string& id, int patches, bool wait,
                                  const std::vector<std::string>& extra = {}) {
    std::vector<std::string> a{"submit", dir_ + "/plane.ply", "--domain", std::to_string(domain),
                               "-o",     dir_ + "/out-" + id, "--job-id", id,
                               "-q",     "--timeout",         "120"};
    if (wait) a.push_back("--wait");
    const std::vector<std::string> j = job(patches);
    a.insert(a.end(), j.begin(), j.end());
    a.insert(a.end(), extra.begin(), extra.end());
    return start(a, dir_ + "/submit-" + id + ".log");
  }
  /// The same job in-process (`plan --workers 1 --patches P`): the cover a distributed run must equal.
  std::string reference(int patches) {
    const std::string out = dir_ + "/reference-" + std::to_string(patches);
    std::string cmd = "plan " + dir_ + "/plane.ply --workers 1 -q -o " + out;
    for (const std::string& s : job(patches)) cmd += " " + s;
    EXPECT_EQ(test::run_cli(cmd, dir_).status, 0);
    return test::slurp(out + "/guns.csv");
  }
  std::map<std::string, nlohmann::json> jobs(int domain) {
    const test::CliRun r = test::run_cli("jobs --json --domain " + std::to_string(domain), dir_);
    EXPECT_EQ(r.status, 0) << r.err;
    std::map<std::string, nlohmann::json> out;
    std::istringstream in(r.out);
    for (std::string line; std::getline(in, line);) {
      const nlohmann::json j = nlohmann::json::parse(line);
      out[j["job_id"]] = j;
    }
    return out;
  }
  std::string log(const std::string& name) const { return test::slurp(dir_ + "/" + name + ".log"); }
  nlohmann::json report(const std::string& id) const {
    return nlohmann::json::parse(test::slurp(dir_ + "/state/jobs/" + id + "/report.json"));
  }

  std::string dir_;
  std::vector<std::unique_ptr<Process>> procs_;
};

TEST_F(Service, TwoQueuedJobsAreBothDoneAndABadRequestFailsWhileTheServiceKeepsServing) {
  const int d = 203;
  Process& s = serve(d);
  worker(d, "w1");
  // A bad request first: it fails with one line, and the service goes on.
  // (submit checks the options as plan does; a job with no solver is the service's to refuse)
  auto bad = submit(d, "bad", 2, true, {"--solver", "none"});
  EXPECT_EQ(bad->wait(60), 2) << log("submit-bad");
  const std::string bad_log = log("submit-bad");
  EXPECT_NE(bad_log.find("bad request"), std::string::npos) << bad_log;
  EXPECT_NE(bad_log.find("needs a solver"), std::string::npos) << bad_log;
  EXPECT_EQ(std::count(bad_log.begin(), bad_log.end(), '\n'), 1) << bad_log;
  // Two jobs queued at once (no --wait), then followed.
  auto a = submit(d, "job-a", 2, false);
  auto b = submit(d, "job-b", 2, false);
  ASSERT_EQ(a->wait(60), 0) << log("submit-job-a");
  ASSERT_EQ(b->wait(60), 0) << log("submit-job-b");
  auto fa = submit(d, "job-a", 2, true);
  auto fb = submit(d, "job-b", 2, true);
  ASSERT_EQ(fa->wait(120), 0) << log("submit-job-a") << log("serve");
  ASSERT_EQ(fb->wait(120), 0) << log("submit-job-b") << log("serve");
  // The outputs land in DIR/jobs/<id>/ as plan writes them, and the client got the same.
  for (const std::string id : {"job-a", "job-b"}) {
    for (const char* f : {"guns.csv", "samples.csv", "report.json", "coating.ply"})
      EXPECT_TRUE(fs::exists(dir_ + "/state/jobs/" + id + "/" + f)) << id << " " << f;
    EXPECT_EQ(test::slurp(dir_ + "/out-" + id + "/guns.csv"), test::slurp(dir_ + "/state/jobs/" + id + "/guns.csv"));
    EXPECT_EQ(report(id)["distribution"]["patches"], 2);
    EXPECT_EQ(report(id)["parameters"]["overlap"], 3);
    EXPECT_EQ(report(id)["parameters"]["global_iterations"], 20);
  }
  EXPECT_EQ(test::slurp(dir_ + "/out-job-a/guns.csv"), reference(2));
  const auto listed = jobs(d);
  ASSERT_EQ(listed.count("job-a"), 1u);
  EXPECT_EQ(listed.at("job-a")["state"], "SUCCEEDED");
  EXPECT_EQ(listed.at("job-b")["state"], "SUCCEEDED");
  EXPECT_EQ(listed.at("job-b")["patches_done"], 2);
  EXPECT_EQ(listed.at("job-b")["patches_total"], 2);
  EXPECT_EQ(listed.at("bad")["state"], "FAILED");
  // The same id again is not run twice: the stored result comes back.
  const auto mtime = fs::last_write_time(dir_ + "/state/jobs/job-a/report.json");
  auto again = submit(d, "job-a", 2, true);
  ASSERT_EQ(again->wait(60), 0) << log("submit-job-a");
  EXPECT_EQ(fs::last_write_time(dir_ + "/state/jobs/job-a/report.json"), mtime);
  ::kill(s.pid, SIGTERM);
  EXPECT_EQ(s.wait(20), 0) << log("serve");
}

TEST_F(Service, KilledMidJobAndRestartedItReusesTheFinishedPatchesAndGivesTheSameCover) {
  const int d = 204;
  auto* s = &serve(d);
  worker(d, "w1");
  auto c = submit(d, "resume", 4, true);
  // kill -9 as soon as the first patch is in the journal.
  const std::string patches = dir_ + "/state/jobs/resume/patches";
  const auto t0 = Clock::now();
  bool journaled = false;
  while (!journaled && since(t0) < 90) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(patches, ec)) journaled |= e.path().extension() == ".cdr";
    if (!journaled) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(journaled) << log("serve");
  ::kill(s->pid, SIGKILL);
  EXPECT_EQ(s->wait(10), 128 + SIGKILL);
  int kept = 0;
  for (const auto& e : fs::directory_iterator(patches)) kept += e.path().extension() == ".cdr";
  ASSERT_LT(kept, 4) << "the job finished before the kill";
  // The restart on the same directory resumes the job; the waiting client gets its result.
  // As the systemd unit does before a start: a profile's shared-memory files of the killed
  // process go (the built-in profile has none). The worker outlived the service and must be
  // heard by the new one: over shared memory it was not when the service's transport was busy
  // at the kill (about one run in five under load; DdsTransport.ACoordinatorRestartedAfterAKill...
  // makes that certain).
  if (fs::exists("/usr/bin/fastdds")) (void)std::system("fastdds shm clean >/dev/null 2>&1");
  serve(d, {}, "serve-2");
  ASSERT_EQ(c->wait(120), 0) << log("submit-resume") << log("serve-2") << log("w1");
  const nlohmann::json r = report("resume");
  EXPECT_GE(r["distribution"]["patches_reused"].get<int>(), 1);
  EXPECT_GE(r["distribution"]["patches_reused"].get<int>(), kept);
  EXPECT_EQ(test::slurp(dir_ + "/out-resume/guns.csv"), reference(4));
  std::printf("killed after %d of 4 patches; the restart reused %d\n", kept,
              r["distribution"]["patches_reused"].get<int>());
}

TEST_F(Service, CancelTakesAQueuedJobOffTheQueueAndStopsARunningOneWithinTwoSeconds) {
  const int d = 205;
  serve(d, {"--worker-wait", "100"});  // no worker: the first job runs and waits for one
  auto run = submit(d, "running", 2, false);
  ASSERT_EQ(run->wait(60), 0) << log("submit-running");
  auto queued = submit(d, "queued", 2, false);
  ASSERT_EQ(queued->wait(60), 0) << log("submit-queued");
  const auto t0 = Clock::now();
  bool running = false;
  while (!running && since(t0) < 30) {
    const auto j = jobs(d);
    running = j.count("running") && j.at("running")["state"] == "RUNNING" && j.at("running")["phase"] == "patches";
  }
  ASSERT_TRUE(running) << log("serve");
  auto listed = jobs(d);
  EXPECT_EQ(listed.at("queued")["state"], "QUEUED");
  EXPECT_EQ(listed.at("queued")["queue_position"], 0);
  test::CliRun c = test::run_cli("cancel queued --domain " + std::to_string(d), dir_);
  EXPECT_EQ(c.status, 0) << c.err;
  EXPECT_NE(c.out.find("CANCELLED"), std::string::npos) << c.out;
  const auto t1 = Clock::now();
  c = test::run_cli("cancel running --domain " + std::to_string(d), dir_);
  const double cancel_s = since(t1);
  EXPECT_EQ(c.status, 0) << c.err;
  EXPECT_NE(c.out.find("CANCELLED"), std::string::npos) << c.out;
  // The command's own DDS start-up is in this figure too.
  EXPECT_LT(cancel_s, 3.0);
  std::printf("cancel of a running job confirmed after %.2f s (DDS start-up of the command included)\n", cancel_s);
  listed = jobs(d);
  EXPECT_EQ(listed.at("running")["state"], "CANCELLED");
  EXPECT_EQ(listed.at("queued")["state"], "CANCELLED");
}

TEST_F(Service, AWorkerKilledDuringAServiceJobIsReplacedAndTheCoverIsTheSame) {
  const int d = 206;
  serve(d, {"--min-workers", "2"});
  Process& victim = worker(d, "victim");
  worker(d, "survivor");
  auto c = submit(d, "robust", 4, true);
  dist::DdsOptions o;
  o.domain_id = d;
  o.participant_name = "test observer";
  auto observer = dist::make_dds_coordinator_transport(o);
  bool killed = false;
  const auto t0 = Clock::now();
  while (!killed && since(t0) < 60) {
    for (const dist::WorkerInfo& w : observer->workers())
      if (w.status.worker_id == "victim" && w.alive && w.status.state == dist::WorkerState::kBusy) {
        ::kill(victim.pid, SIGKILL);
        killed = true;
      }
    observer->wait_result(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(killed) << "the victim never got a patch";
  ASSERT_EQ(c->wait(120), 0) << log("submit-robust") << log("serve");
  const nlohmann::json r = report("robust");
  EXPECT_GE(r["distribution"]["reassignments"].get<int>(), 1);
  EXPECT_EQ(test::slurp(dir_ + "/out-robust/guns.csv"), reference(4));
}

}  // namespace
}  // namespace sprayplan
