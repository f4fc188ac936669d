// bench_dds_transport: what the Fast DDS transport costs on this machine.
//   - big tasks and results: a coordinator transport and a worker transport in one process (two
//     participants, intraprocess delivery off, so samples go through the profile's transports:
//     UDPv4 on 127.0.0.1 with the built-in profile, shared memory with a profile that has it). Per size: publish_task
//     (conversion, serialisation, send), the time until the worker holds the task (transfer, deserialisation,
//     conversion, validation), and a result of the same size back.
//   - liveliness: a worker in a child process is SIGKILLed; the time until the coordinator's
//     workers() says alive = false.
// Usage: bench_dds_transport [--profile FILE] [--domain N] [--sizes 1,10,20,50] [--reps 3] [--kills 3]
//                            [--lease 2]
// Uses the built-in localhost profile unless --profile; domain 200 by default (never 0).

#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dds_convert.h"
#include "dds_transport.h"
#include "sprayplan/options_json.h"
#include "sprayplanPubSubTypes.h"

extern char** environ;

using namespace sprayplan;
using namespace sprayplan::dist;
using Clock = std::chrono::steady_clock;

namespace {

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// A task of about `mb` MB: 69 bytes a sample.
PatchTask make_task(const std::string& job, int patch, double mb) {
  const auto n = static_cast<Index>(mb * 1e6 / 69);
  PatchTask t;
  t.job_id = job;
  t.patch_id = patch;
  t.sample_ids.resize(n);
  t.sample_position = Points::Random(n, 3);
  t.sample_normal = Points::Zero(n, 3);
  t.sample_normal.col(2).setOnes();
  t.target_mm = Eigen::VectorXd::Constant(n, 0.1);
  t.background_mm = Eigen::VectorXd::Zero(n);
  t.interior.assign(n, 1);
  for (Index i = 0; i < n; ++i) t.sample_ids[i] = i;
  t.owned_samples = n;
  PatchTask::Level g;
  g.spacing_mm = 10;
  g.gun_ids = {0};
  g.base = Points::Zero(1, 3);
  g.direction = Points::Zero(1, 3);
  g.direction(0, 2) = -1;
  g.on_strip = {0};
  g.distance_lo_mm = Eigen::VectorXd::Constant(1, 32.5);
  g.distance_hi_mm = Eigen::VectorXd::Constant(1, 65);
  g.owned_guns = 1;
  t.levels.push_back(g);
  return t;
}

// A result of about `mb` MB: 12 bytes a sample, 20 a gun.
PatchResult make_result(const std::string& job, int patch, double mb) {
  const auto n = static_cast<Index>(mb * 1e6 / 32);
  PatchResult r;
  r.job_id = job;
  r.patch_id = patch;
  r.worker_id = "bench";
  r.gun_ids.resize(n);
  r.sample_ids.resize(n);
  for (Index i = 0; i < n; ++i) r.gun_ids[i] = r.sample_ids[i] = i;
  r.distance_mm = Eigen::VectorXd::Constant(n, 50);
  r.time_s = Eigen::VectorXd::Constant(n, 1);
  r.weight = Eigen::VectorXd::Constant(n, 1);
  return r;
}

JobDescription make_job(const std::string& id) {
  JobDescription j;
  j.job_id = id;
  j.workpiece.vertices = Points::Random(3, 3);
  j.workpiece.faces.resize(1, 3);
  j.workpiece.faces << 0, 1, 2;
  j.settings.options_json = options_to_json(PlanOptions{}).dump();
  j.settings.profile_h_per_sr.assign(256, 1);
  j.settings.efficiency_zeta.assign(91, 0.5);
  j.patches = 1;
  return j;
}

WorkerStatus status(const std::string& id) {
  WorkerStatus s;
  s.worker_id = id;
  s.host = "bench";
  return s;
}

bool alive(CoordinatorTransport& c, const std::string& id) {
  for (const WorkerInfo& w : c.workers())
    if (w.status.worker_id == id) return w.alive;
  return false;
}

template <class F>
bool wait_for(F f, double s) {
  const auto t0 = Clock::now();
  while (since(t0) < s) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return f();
}

int child_worker(const DdsOptions& o, const std::string& id) {
  auto w = make_dds_worker_transport(o, id);
  const pid_t parent = getppid();
  for (int i = 0; i < 400 && getppid() == parent; ++i) {
    w->publish_status(status(id));
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  DdsOptions o;
  o.domain_id = 200;
  std::vector<double> sizes{1, 10, 20, 50};
  int reps = 3, kills = 3;
  std::string child_id;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--profile")
      o.profile_file = next();
    else if (a == "--domain")
      o.domain_id = std::atoi(next().c_str());
    else if (a == "--lease")
      o.lease_s = std::atof(next().c_str());
    else if (a == "--reps")
      reps = std::atoi(next().c_str());
    else if (a == "--kills")
      kills = std::atoi(next().c_str());
    else if (a == "--child")
      child_id = next();
    else if (a == "--sizes") {
      sizes.clear();
      std::stringstream ss(next());
      for (std::string s; std::getline(ss, s, ',');) sizes.push_back(std::atof(s.c_str()));
    } else {
      std::fprintf(stderr,
                   "usage: %s [--profile FILE] [--domain N] [--sizes 1,10,20,50] [--reps 3] [--kills 3] [--lease 2]\n",
                   argv[0]);
      return 2;
    }
  }
  eprosima::fastrtps::LibrarySettingsAttributes lib;
  lib.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(lib);
  try {
    if (!child_id.empty()) return child_worker(o, child_id);

    std::printf("profile: %s, domain %d\n", o.profile_file.empty() ? "built-in localhost" : o.profile_file.c_str(),
                o.domain_id);
    auto t0 = Clock::now();
    auto coord = make_dds_coordinator_transport(o);
    auto worker = make_dds_worker_transport(o, "bench");
    std::printf("two participants created in %.3f s\n", since(t0));
    worker->publish_status(status("bench"));
    if (!wait_for([&] { return alive(*coord, "bench"); }, 10)) {
      std::printf("the worker was not discovered\n");
      return 1;
    }
    std::printf("discovered after %.3f s\n", since(t0));
    coord->publish_job(make_job("bench-job"));
    // Where the time goes, without DDS: conversion and serialisation of one task.
    std::printf("%8s %10s %10s %10s %10s (one task, no DDS)\n", "MB", "to_dds_s", "serial_s", "deser_s", "from_dds_s");
    for (double mb : sizes) {
      const PatchTask task = make_task("bench-job", 0, mb);
      auto c0 = Clock::now();
      sprayplan::dds::PatchTask d = to_dds(task);
      const double to_s = since(c0);
      sprayplan::dds::PatchTaskPubSubType type;
      eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&d)());
      c0 = Clock::now();
      type.serialize(&d, &payload);
      const double ser_s = since(c0);
      sprayplan::dds::PatchTask back;
      c0 = Clock::now();
      type.deserialize(&payload, &back);
      const double deser_s = since(c0);
      PatchTask out;
      std::string why;
      c0 = Clock::now();
      from_dds(back, &out, &why);
      const double from_s = since(c0);
      std::printf("%8.1f %10.4f %10.4f %10.4f %10.4f (%u bytes serialised)\n", mb, to_s, ser_s, deser_s, from_s,
                  payload.length);
    }
    std::printf("%8s %12s %12s %12s %12s %12s\n", "MB", "publish_s", "arrive_s", "result_pub_s", "result_s",
                "round_trip_s");
    int patch = 0;
    for (double mb : sizes) {
      std::vector<double> pub, arrive, rpub, rarrive, rt;
      const PatchTask task = make_task("bench-job", 0, mb);
      const PatchResult res = make_result("bench-job", 0, mb);
      for (int r = 0; r < reps; ++r) {
        PatchTask t = task;
        t.patch_id = ++patch;
        PatchResult back = res;
        back.patch_id = patch;
        t0 = Clock::now();
        coord->publish_task(t);
        pub.push_back(since(t0));
        if (!wait_for([&] { return worker->task("bench-job", patch) != nullptr; }, 60)) {
          std::printf("%8.1f task lost\n", mb);
          return 1;
        }
        arrive.push_back(since(t0));
        const auto t1 = Clock::now();
        worker->publish_result(back);
        rpub.push_back(since(t1));
        auto got = coord->wait_result(std::chrono::seconds(60));
        while (got && got->patch_id != patch) got = coord->wait_result(std::chrono::seconds(60));
        if (!got) {
          std::printf("%8.1f result lost\n", mb);
          return 1;
        }
        rarrive.push_back(since(t1));
        rt.push_back(since(t0));
      }
      std::printf("%8.1f %12.4f %12.4f %12.4f %12.4f %12.4f\n", mb, median(pub), median(arrive), median(rpub),
                  median(rarrive), median(rt));
    }
    coord->end_job("bench-job");
    worker.reset();

    // Liveliness of a SIGKILLed worker process.
    const std::string exe = std::filesystem::read_symlink("/proc/self/exe").string();
    std::vector<double> noticed;
    for (int k = 0; k < kills; ++k) {
      const std::string id = "victim" + std::to_string(k);
      std::vector<std::string> args{
          exe, "--domain", std::to_string(o.domain_id), "--lease", std::to_string(o.lease_s), "--child", id};
      if (!o.profile_file.empty()) args.insert(args.end(), {"--profile", o.profile_file});
      std::vector<char*> argv_c;
      argv_c.reserve(args.size() + 1);
      for (auto& s : args) argv_c.push_back(s.data());
      argv_c.push_back(nullptr);
      pid_t pid;
      if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv_c.data(), environ) != 0) return 1;
      if (!wait_for([&] { return alive(*coord, id); }, 10)) {
        std::printf("victim %d not discovered\n", k);
        ::kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
        return 1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      ::kill(pid, SIGKILL);
      t0 = Clock::now();
      waitpid(pid, nullptr, 0);
      coord->workers();
      while (alive(*coord, id) && since(t0) < 30) coord->wait_result(std::chrono::seconds(30));
      noticed.push_back(since(t0));
    }
    for (double s : noticed) std::printf("SIGKILLed worker: alive = false after %.3f s\n", s);
    std::printf("lease %.1f s: median %.3f s\n", o.lease_s, median(noticed));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_dds_transport: %s\n", e.what());
    return 4;
  }
  return 0;
}
