// A red-team participant for the DDS-Security tests (tests/test_security.cpp): it publishes
// PatchResults of the right shape with forged values (every spray time 0), for patches it was
// never given, as the red team's program did against the plain protocol.
//
//   sprayplan_test_forger record --domain D [--security DIR] --out FILE [--seconds S]
//     Announces itself as an idle worker, waits for an assignment, then reads the job and every
//     task, forges a result for every patch, publishes them and keeps doing so for S seconds
//     (default 30). FILE gets the wire job id and each patch's owned gun and sample ids: the
//     shape a forger needs, which a secure run never shows it.
//   sprayplan_test_forger replay --domain D [--security DIR] --in FILE [--seconds S]
//     Publishes the forged results of FILE every 0.2 s for S seconds.
// Prints one JSON line when it ends (after S seconds or at SIGTERM):
// {"published": N, "assignments": N, "tasks_read": N}.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "dds_transport.h"
#include "sprayplan/error.h"

namespace {

using namespace sprayplan;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

// SIGTERM ends the run early (the tests stop it once the job is over); it still prints its line.
std::atomic<bool> g_stop{false};
extern "C" void stop(int) { g_stop = true; }

dist::PatchResult forged(const std::string& job, int patch, const std::vector<Index>& guns,
                         const std::vector<Index>& samples, const std::vector<double>& distance) {
  dist::PatchResult r;
  r.job_id = job;
  r.patch_id = patch;
  r.worker_id = "forger";
  r.attempt = 1;
  r.ok = true;
  r.gun_ids = guns;
  r.sample_ids = samples;
  r.distance_mm = Eigen::Map<const Eigen::VectorXd>(distance.data(), static_cast<Eigen::Index>(distance.size()));
  r.time_s = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(guns.size()));
  r.weight = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(samples.size()));
  r.iterations = {1};
  return r;
}

int run(int argc, char** argv) {
  if (argc < 2) throw usage_error("usage: sprayplan_test_forger record|replay --domain D [--security DIR] ...");
  const std::string mode = argv[1];
  dist::DdsOptions dds;
  std::string file;
  double seconds = 30;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--domain")
      dds.domain_id = std::stoi(v);
    else if (k == "--security")
      dds.security_dir = v;
    else if (k == "--profile")
      dds.profile_file = v;
    else if (k == "--out" || k == "--in")
      file = v;
    else if (k == "--seconds")
      seconds = std::stod(v);
    else
      throw usage_error("unknown option " + k);
  }
  dds.participant_name = "forger";
  auto t = dist::make_dds_worker_transport(dds, "forger");
  const auto t0 = Clock::now();
  std::signal(SIGTERM, stop);
  auto left = [&] { return !g_stop && std::chrono::duration<double>(Clock::now() - t0).count() < seconds; };
  std::vector<dist::PatchResult> results;
  long published = 0, assignments = 0, tasks_read = 0;
  if (mode == "record") {
    dist::WorkerStatus s;
    s.worker_id = "forger";
    s.host = "forger";
    s.visibility = "embree";
    t->publish_status(s);
    std::string job;
    while (left() && job.empty()) {
      if (auto a = t->wait_assignment(std::chrono::milliseconds(200))) {
        ++assignments;
        job = a->job_id;
      }
      t->publish_status(s);
    }
    json out = {{"job_id", job}, {"patches", json::array()}};
    std::shared_ptr<const dist::JobDescription> jd;
    while (left() && !job.empty() && !(jd = t->job(job))) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    for (int p = 0; jd && p < jd->patches && left(); ++p) {
      std::shared_ptr<const dist::PatchTask> task;
      while (left() && !(task = t->task(job, p))) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (!task) break;
      ++tasks_read;
      const dist::PatchTask::Level& fine = task->levels.back();
      std::vector<Index> guns(fine.gun_ids.begin(), fine.gun_ids.begin() + fine.owned_guns);
      std::vector<Index> samples(task->sample_ids.begin(), task->sample_ids.begin() + task->owned_samples);
      std::vector<double> distance;
      distance.reserve(static_cast<std::size_t>(fine.owned_guns));
      for (Index g = 0; g < fine.owned_guns; ++g)
        distance.push_back(0.5 * (fine.distance_lo_mm[g] + fine.distance_hi_mm[g]));
      results.push_back(forged(job, p, guns, samples, distance));
      out["patches"].push_back(
          {{"patch_id", p}, {"gun_ids", guns}, {"sample_ids", samples}, {"distance_mm", distance}});
    }
    std::ofstream(file) << out.dump() << "\n";
  } else if (mode == "replay") {
    std::ifstream in(file);
    if (!in) throw environment_error("cannot read " + file);
    const json j = json::parse(in);
    for (const json& p : j["patches"])
      results.push_back(forged(j["job_id"], p["patch_id"], p["gun_ids"].get<std::vector<Index>>(),
                               p["sample_ids"].get<std::vector<Index>>(), p["distance_mm"].get<std::vector<double>>()));
  } else {
    throw usage_error("the mode is record or replay, not " + mode);
  }
  do {
    for (const dist::PatchResult& r : results) {
      t->publish_result(r);
      ++published;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  } while (left() && !results.empty());
  std::printf(
      "%s\n",
      json({{"published", published}, {"assignments", assignments}, {"tasks_read", tasks_read}}).dump().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const sprayplan::Error& e) {
    std::fprintf(stderr, "sprayplan_test_forger: %s\n", e.what());
    return e.exit_status();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sprayplan_test_forger: %s\n", e.what());
    return 4;
  }
}
