// Multi-process jobs (issue 5): `sprayplan coordinator` and `sprayplan worker` as separate
// processes on a private DDS domain, with the built-in localhost-only profile. CTest runs these
// (MultiProcess.*) as one entry inside a loopback-only network namespace (run_in_netns.sh).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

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

class MultiProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::scratch_dir(std::string("mp-") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    ASSERT_EQ(test::run_cli("generate plane --edge-length 5 -o " + dir_ + "/plane.ply", dir_).status, 0);
  }
  /// A small job: a 200 mm plate at coarse densities, a few seconds on two cores.
  std::vector<std::string> job(int patches, const std::string& out) const {
    return {"--sample-spacing",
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
            std::to_string(patches),
            "-o",
            out,
            "-q"};
  }
  std::unique_ptr<Process> worker(int domain, const std::string& id) const {
    return start(
        {"worker", "--domain", std::to_string(domain), "--id", id, "--threads", "1", "--idle-exit", "60", "-q"},
        dir_ + "/" + id + ".log");
  }
  std::unique_ptr<Process> coordinator(int domain, int patches, int min_workers, const std::string& out) const {
    std::vector<std::string> args{"coordinator",   dir_ + "/plane.ply",         "--domain",      std::to_string(domain),
                                  "--min-workers", std::to_string(min_workers), "--worker-wait", "60"};
    const std::vector<std::string> j = job(patches, dir_ + "/" + out);
    args.insert(args.end(), j.begin(), j.end());
    return start(args, dir_ + "/" + out + ".log");
  }
  /// The same job through the in-process transport, for comparison.
  std::string in_process(int patches) const {
    std::string out = dir_ + "/in-process-" + std::to_string(patches);
    std::string cmd = "plan " + dir_ + "/plane.ply --workers 2";
    for (const std::string& s : job(patches, out)) cmd += " " + s;
    EXPECT_EQ(test::run_cli(cmd, dir_).status, 0);
    return out;
  }
  nlohmann::json report(const std::string& out) const {
    return nlohmann::json::parse(test::slurp(dir_ + "/" + out + "/report.json"));
  }
  std::string dir_;
};

TEST_F(MultiProcess, CoordinatorAndTwoWorkersFinishAJobLikeTheInProcessRun) {
  auto w1 = worker(190, "w1");
  auto w2 = worker(190, "w2");
  auto c = coordinator(190, 2, 2, "dds");
  ASSERT_EQ(c->wait(120), 0) << test::slurp(dir_ + "/dds.log");
  const nlohmann::json r = report("dds");
  EXPECT_EQ(r["distribution"]["transport"], "fast-dds");
  EXPECT_EQ(r["distribution"]["workers"], 2);
  EXPECT_EQ(r["distribution"]["rejected_messages"], 0);
  // Same code, same numbers: the DDS run and the in-process run give the same cover, digit for
  // digit (each patch's solve depends only on its task, and every kernel is deterministic).
  const std::string local = in_process(2);
  EXPECT_EQ(test::slurp(dir_ + "/dds/guns.csv"), test::slurp(local + "/guns.csv"));
}

TEST_F(MultiProcess, AWorkerKilledMidJobIsReplacedAndTheCoverIsTheSame) {
  auto w1 = worker(191, "victim");
  auto w2 = worker(191, "survivor");
  auto c = coordinator(191, 4, 2, "dds");
  // Watch the workers as the coordinator does, and SIGKILL the victim while it solves a patch.
  dist::DdsOptions o;
  o.domain_id = 191;
  o.participant_name = "test observer";
  auto observer = dist::make_dds_coordinator_transport(o);
  bool killed = false;
  int killed_patch = -1;
  const auto t0 = Clock::now();
  while (!killed && std::chrono::duration<double>(Clock::now() - t0).count() < 60) {
    for (const dist::WorkerInfo& w : observer->workers())
      if (w.status.worker_id == "victim" && w.alive && w.status.state == dist::WorkerState::kBusy) {
        ::kill(w1->pid, SIGKILL);
        killed = true;
        killed_patch = w.status.patch_id;
      }
    observer->wait_result(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(killed) << "the victim never got a patch";
  ASSERT_EQ(c->wait(120), 0) << test::slurp(dir_ + "/dds.log");
  const nlohmann::json r = report("dds");
  EXPECT_GE(r["distribution"]["reassignments"].get<int>(), 1);
  // The patch it died on went to the survivor. A patch the victim finished before the observer
  // saw it busy again (status samples can trail a fast solve) is legitimately its own.
  int survivors = 0;
  for (const auto& p : r["distribution"]["per_patch"]) {
    if (p["patch"] == killed_patch) {
      EXPECT_EQ(p["worker"], "survivor") << "patch " << killed_patch;
    }
    survivors += p["worker"] == "survivor" ? 1 : 0;
  }
  EXPECT_GE(survivors, 2) << "the survivor solves its own patches and the one the victim died on";
  const std::string local = in_process(4);
  EXPECT_EQ(test::slurp(dir_ + "/dds/guns.csv"), test::slurp(local + "/guns.csv"));
  if (std::filesystem::exists("/usr/bin/fastdds")) (void)std::system("fastdds shm clean >/dev/null 2>&1");
}

// Red team: both workers SIGSTOP'd for 5 s delivered their patches after resuming, but the
// coordinator exited 4 ("every worker was lost and none came back within 30 s").
TEST_F(MultiProcess, BothWorkersStoppedForFiveSecondsStillFinishTheJob) {
  auto w1 = worker(194, "s1");
  auto w2 = worker(194, "s2");
  std::vector<std::string> args{"coordinator", dir_ + "/plane.ply", "--domain", "194", "--min-workers",
                                "2",           "--worker-wait",     "30"};
  const std::vector<std::string> j = job(4, dir_ + "/dds");
  args.insert(args.end(), j.begin(), j.end());
  auto c = start(args, dir_ + "/dds.log");
  dist::DdsOptions o;
  o.domain_id = 194;
  o.participant_name = "test observer";
  auto observer = dist::make_dds_coordinator_transport(o);
  bool stopped = false;
  const auto t0 = Clock::now();
  while (!stopped && std::chrono::duration<double>(Clock::now() - t0).count() < 60) {
    for (const dist::WorkerInfo& w : observer->workers())
      if (w.alive && w.status.state == dist::WorkerState::kBusy) stopped = true;
    if (!stopped) observer->wait_result(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(stopped) << "no worker got a patch";
  ::kill(w1->pid, SIGSTOP);
  ::kill(w2->pid, SIGSTOP);
  std::this_thread::sleep_for(std::chrono::seconds(5));
  ::kill(w1->pid, SIGCONT);
  ::kill(w2->pid, SIGCONT);
  ASSERT_EQ(c->wait(120), 0) << test::slurp(dir_ + "/dds.log");
  const nlohmann::json r = report("dds");
  EXPECT_GE(r["distribution"]["reassignments"].get<int>(), 1);  // both were lost for a while
  EXPECT_EQ(test::slurp(dir_ + "/dds/guns.csv"), test::slurp(in_process(4) + "/guns.csv"));
}

TEST_F(MultiProcess, AWorkerStartedAfterTheCoordinatorStillGetsWork) {
  auto c = coordinator(192, 2, 1, "dds");
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the job and tasks are out by now
  auto late = worker(192, "late");
  ASSERT_EQ(c->wait(120), 0) << test::slurp(dir_ + "/dds.log");
  const nlohmann::json r = report("dds");
  for (const auto& p : r["distribution"]["per_patch"]) EXPECT_EQ(p["worker"], "late");
}

TEST_F(MultiProcess, NoWorkerMeansExitFourWithOneLine) {
  auto c = start({"coordinator", dir_ + "/plane.ply", "--domain", "193", "--worker-wait", "2", "--patches", "2", "-o",
                  dir_ + "/none", "-q"},
                 dir_ + "/none.log");
  EXPECT_EQ(c->wait(60), 4);
  const std::string log = test::slurp(dir_ + "/none.log");
  EXPECT_NE(log.find("worker"), std::string::npos) << log;
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
}

}  // namespace
}  // namespace sprayplan
