// The Fast DDS transport (idl/dds_transport.h): a coordinator transport and a worker transport,
// in one process or in child processes, on private domain ids 180 + n (never 0), with the
// built-in localhost profile. Intraprocess delivery is switched off so that samples really go
// through the profile's transport (UDPv4 on 127.0.0.1).
//
// CTest runs these in a loopback-only network namespace where `ip netns` is permitted
// (tests/run_in_netns.sh), so nothing can leave the machine; elsewhere directly.
//
// The DdsHelper.* tests are the child processes' entry points (skipped unless their environment
// variables are set).

#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "dds_convert.h"
#include "dds_service.h"
#include "dds_transport.h"
#include "sprayplan/error.h"
#include "sprayplan/options_json.h"
#include "sprayplanPubSubTypes.h"

extern char** environ;

namespace sprayplan::dist {
namespace {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using eprosima::fastrtps::types::ReturnCode_t;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

DdsOptions options(int n) {
  DdsOptions o;
  o.domain_id = 180 + n;
  return o;
}

// Polls `f` every 5 ms until it holds or `seconds` pass.
bool eventually(const std::function<bool()>& f, double seconds) {
  const auto t0 = Clock::now();
  while (since(t0) < seconds) {
    if (f()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return f();
}

class DdsTransport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    eprosima::fastrtps::LibrarySettingsAttributes s;
    s.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(s);
  }
};

// ---------------------------------------------------------------------------------------------
// Messages with every field set to something recognisable.

JobDescription make_job(const std::string& id) {
  JobDescription j;
  j.job_id = id;
  j.workpiece.vertices.resize(4, 3);
  j.workpiece.vertices << 0, 0, 0, 100, 0, 0, 100, 50, 0, 0, 50, 0.5;
  j.workpiece.faces.resize(2, 3);
  j.workpiece.faces << 0, 1, 2, 0, 2, 3;
  j.workpiece.vertex_target_mm = Eigen::VectorXd::Constant(4, 0.1);
  PlanOptions o;
  o.distance_min_mm = 30;
  o.distance_max_mm = 70;
  o.deposition.opening_angle_deg = 20;
  o.deposition.flow_rate_mm3_per_s = 50;
  o.cd = 4;
  o.ct = 6;
  o.neighbour_angle_deg = 33;
  o.min_reach_pct = 25;
  o.solver = SolverKind::kDescent;
  o.max_iterations = 123;
  o.relative_decrease = 1e-4;
  o.wls_rounds = 3;
  o.wls_max_iterations = 77;
  o.coarse_max_iterations = 7;
  o.wls_solver = SolverKind::kGaussNewton;
  o.cg_max_iterations = 17;
  o.cg_tolerance = 0.07;
  o.visibility = "egl";
  o.deposition.profile_csv = "/on/the/coordinator/profile.csv";  // a path no worker PC has
  SolveSettings& s = j.settings;
  s.options_json = options_to_json(o).dump();
  for (int i = 0; i < 300; ++i) s.profile_h_per_sr.push_back(1.0 + i * 0.01);
  for (int i = 0; i <= 90; ++i) s.efficiency_zeta.push_back(std::cos(i * std::numbers::pi / 180));
  s.efficiency_zeta.back() = 0;
  j.patches = 3;
  return j;
}

PatchTask make_task(const std::string& job, std::int32_t patch, Index samples, Index guns = 40) {
  PatchTask t;
  t.job_id = job;
  t.patch_id = patch;
  t.sample_ids.resize(samples);
  t.sample_position.resize(samples, 3);
  t.sample_normal.resize(samples, 3);
  t.target_mm.resize(samples);
  t.background_mm.resize(samples);
  t.interior.resize(samples);
  for (Index i = 0; i < samples; ++i) {
    t.sample_ids[i] = 1000 + i;
    t.sample_position.row(i) << i * 0.5, i * 0.25 + patch, 3.0;
    const double a = i * 0.001;
    t.sample_normal.row(i) << std::sin(a), 0, std::cos(a);
    t.target_mm[i] = 0.1 + 1e-6 * i;
    t.background_mm[i] = 1e-3 * (i % 7);
    t.interior[i] = i % 3 == 0;
  }
  t.owned_samples = samples / 2;
  for (int l = 0; l < 2; ++l) {
    PatchTask::Level g;
    const Index n = guns * (l + 1);
    g.spacing_mm = 20.0 / (l + 1);
    g.base.resize(n, 3);
    g.direction.resize(n, 3);
    for (Index k = 0; k < n; ++k) {
      g.gun_ids.push_back(10 * l + k);
      g.base.row(k) << k, -k, 40 + l;
      g.direction.row(k) << 0, std::sin(0.01 * k), -std::cos(0.01 * k);
      g.on_strip.push_back(k % 2);
    }
    g.distance_lo_mm = Eigen::VectorXd::LinSpaced(n, 32.5, 40);
    g.distance_hi_mm = Eigen::VectorXd::LinSpaced(n, 50, 65);
    g.owned_guns = n - 1;
    t.levels.push_back(std::move(g));
  }
  const Index n0 = static_cast<Index>(t.levels[0].gun_ids.size());
  t.start_distance_mm = Eigen::VectorXd::LinSpaced(n0, 40, 60);
  t.start_time_s = Eigen::VectorXd::LinSpaced(n0, 0.3, 0.5);
  t.start_scale = 0.4987;
  return t;
}

PatchResult make_result(const std::string& job, std::int32_t patch, const std::string& worker) {
  PatchResult r;
  r.job_id = job;
  r.patch_id = patch;
  r.worker_id = worker;
  r.attempt = 2;
  r.gun_ids = {5, 6, 9};
  r.distance_mm = Eigen::Vector3d(40, 45.5, 60);
  r.time_s = Eigen::Vector3d(0.5, 0.25, 1.5);
  r.sample_ids = {1, 2, 3, 4};
  r.weight = Eigen::Vector4d(1, 0.5, 2, 0);
  r.pairs = 1234567890123;
  r.iterations = {10, 20, 5};
  r.objective = 0.0123;
  r.kept_wls_round = 2;
  r.visibility_s = 0.1;
  r.solve_s = 1.25;
  r.total_s = 1.5;
  return r;
}

WorkerStatus make_status(const std::string& id, WorkerState state = WorkerState::kIdle) {
  WorkerStatus s;
  s.worker_id = id;
  s.host = "cellpc-7";
  s.threads = 6;
  s.state = state;
  s.job_id = state == WorkerState::kBusy ? "job-a" : "";
  s.patch_id = state == WorkerState::kBusy ? 2 : -1;
  s.visibility = "embree 3.13.5";
  return s;
}

void expect_same(const JobDescription& a, const JobDescription& b) {
  EXPECT_EQ(a.protocol_version, b.protocol_version);
  EXPECT_EQ(a.job_id, b.job_id);
  EXPECT_TRUE(a.workpiece.vertices == b.workpiece.vertices);
  EXPECT_TRUE(a.workpiece.faces == b.workpiece.faces);
  EXPECT_TRUE(a.workpiece.vertex_target_mm == b.workpiece.vertex_target_mm);
  const SolveSettings &s = a.settings, &t = b.settings;
  EXPECT_EQ(s.options_json, t.options_json);
  EXPECT_EQ(s.profile_h_per_sr, t.profile_h_per_sr);
  EXPECT_EQ(s.efficiency_zeta, t.efficiency_zeta);
  // What the worker solves with: every setting, through the same derivation as a local plan.
  const HierarchyOptions h = solve_options(t).hierarchy();
  EXPECT_EQ(h.distance_min_mm, 30);
  EXPECT_EQ(h.distance_max_mm, 70);
  EXPECT_EQ(h.objective.cd, 4);
  EXPECT_EQ(h.objective.ct, 6);
  EXPECT_EQ(h.objective.neighbour_max_angle_deg, 33);
  EXPECT_EQ(h.reach_min_fraction, 0.25);
  EXPECT_EQ(h.solver.kind, SolverKind::kDescent);
  EXPECT_EQ(h.solver.max_iterations, 123);
  EXPECT_EQ(h.solver.relative_decrease, 1e-4);
  EXPECT_EQ(h.wls_rounds, 3);
  EXPECT_EQ(h.wls_max_iterations, 77);
  EXPECT_EQ(h.coarse_max_iterations, 7);
  EXPECT_EQ(h.wls_solver, SolverKind::kGaussNewton);
  EXPECT_EQ(h.wls_relative_decrease, 1e-4);  // Gauss–Newton's own
  EXPECT_EQ(h.solver.cg_max_iterations, 17);
  EXPECT_EQ(h.solver.cg_tolerance, 0.07);
  EXPECT_EQ(solve_options(t).visibility, "egl");
  EXPECT_EQ(solve_options(t).deposition.opening_angle_deg, 20);
  EXPECT_EQ(solve_options(t).deposition.profile_csv, "");  // the tables travel instead
  EXPECT_EQ(a.patches, b.patches);
}

void expect_same(const PatchTask& a, const PatchTask& b) {
  EXPECT_EQ(a.protocol_version, b.protocol_version);
  EXPECT_EQ(a.job_id, b.job_id);
  EXPECT_EQ(a.patch_id, b.patch_id);
  EXPECT_EQ(a.sample_ids, b.sample_ids);
  EXPECT_TRUE(a.sample_position == b.sample_position);
  EXPECT_TRUE(a.sample_normal == b.sample_normal);
  EXPECT_TRUE(a.target_mm == b.target_mm);
  EXPECT_TRUE(a.background_mm == b.background_mm);
  EXPECT_EQ(a.interior, b.interior);
  EXPECT_EQ(a.owned_samples, b.owned_samples);
  EXPECT_TRUE(a.start_distance_mm == b.start_distance_mm);
  EXPECT_TRUE(a.start_time_s == b.start_time_s);
  EXPECT_EQ(a.start_scale, b.start_scale);
  ASSERT_EQ(a.levels.size(), b.levels.size());
  for (size_t l = 0; l < a.levels.size(); ++l) {
    EXPECT_EQ(a.levels[l].spacing_mm, b.levels[l].spacing_mm);
    EXPECT_EQ(a.levels[l].gun_ids, b.levels[l].gun_ids);
    EXPECT_TRUE(a.levels[l].base == b.levels[l].base);
    EXPECT_TRUE(a.levels[l].direction == b.levels[l].direction);
    EXPECT_EQ(a.levels[l].on_strip, b.levels[l].on_strip);
    EXPECT_TRUE(a.levels[l].distance_lo_mm == b.levels[l].distance_lo_mm);
    EXPECT_TRUE(a.levels[l].distance_hi_mm == b.levels[l].distance_hi_mm);
    EXPECT_EQ(a.levels[l].owned_guns, b.levels[l].owned_guns);
  }
}

void expect_same(const PatchResult& a, const PatchResult& b) {
  EXPECT_EQ(a.protocol_version, b.protocol_version);
  EXPECT_EQ(a.job_id, b.job_id);
  EXPECT_EQ(a.patch_id, b.patch_id);
  EXPECT_EQ(a.worker_id, b.worker_id);
  EXPECT_EQ(a.attempt, b.attempt);
  EXPECT_EQ(a.ok, b.ok);
  EXPECT_EQ(a.error, b.error);
  EXPECT_EQ(a.gun_ids, b.gun_ids);
  EXPECT_TRUE(a.distance_mm == b.distance_mm);
  EXPECT_TRUE(a.time_s == b.time_s);
  EXPECT_EQ(a.sample_ids, b.sample_ids);
  EXPECT_TRUE(a.weight == b.weight);
  EXPECT_EQ(a.pairs, b.pairs);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.objective, b.objective);
  EXPECT_EQ(a.kept_wls_round, b.kept_wls_round);
  EXPECT_EQ(a.visibility_s, b.visibility_s);
  EXPECT_EQ(a.solve_s, b.solve_s);
  EXPECT_EQ(a.total_s, b.total_s);
}

void expect_same(const WorkerStatus& a, const WorkerStatus& b) {
  EXPECT_EQ(a.worker_id, b.worker_id);
  EXPECT_EQ(a.host, b.host);
  EXPECT_EQ(a.threads, b.threads);
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.job_id, b.job_id);
  EXPECT_EQ(a.patch_id, b.patch_id);
  EXPECT_EQ(a.visibility, b.visibility);
}

std::optional<WorkerInfo> find_worker(CoordinatorTransport& c, const std::string& id) {
  for (const WorkerInfo& w : c.workers())
    if (w.status.worker_id == id) return w;
  return std::nullopt;
}

bool worker_alive(CoordinatorTransport& c, const std::string& id) {
  auto w = find_worker(c, id);
  return w && w->alive;
}

// ---------------------------------------------------------------------------------------------
// A raw participant for what the transports never do: write invalid samples, read job status.
// Created after a transport, so the localhost profile is already loaded.

struct RawDds {
  explicit RawDds(int domain) {
    auto* f = fdds::DomainParticipantFactory::get_instance();
    fdds::DomainParticipantQos q;
    EXPECT_EQ(f->get_participant_qos_from_profile("sprayplan_participant", q), ReturnCode_t::RETCODE_OK);
    participant = f->create_participant(domain, q);
    EXPECT_NE(participant, nullptr);
    publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  }
  ~RawDds() {
    participant->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  }
  fdds::Topic* topic(const std::string& name, fdds::TopicDataType* type) {
    fdds::TypeSupport ts(type);
    ts.register_type(participant);
    return participant->create_topic(name, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  }
  fdds::DataWriter* writer(fdds::Topic* t) {
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    q.resource_limits().max_instances = 0;
    q.resource_limits().max_samples = 0;
    return publisher->create_datawriter(t, q);
  }
  fdds::DataReader* reader(fdds::Topic* t) {
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    return subscriber->create_datareader(t, q);
  }
  fdds::DomainParticipant* participant = nullptr;
  fdds::Publisher* publisher = nullptr;
  fdds::Subscriber* subscriber = nullptr;
};

bool matched(fdds::DataWriter* w) {
  fdds::PublicationMatchedStatus s;
  w->get_publication_matched_status(s);
  return s.current_count > 0;
}

// ---------------------------------------------------------------------------------------------
// Child processes: this test binary again, running one DdsHelper test.

std::string self_exe() { return std::filesystem::read_symlink("/proc/self/exe").string(); }

pid_t spawn_helper(const std::string& test, const std::vector<std::string>& extra_env) {
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) env.emplace_back(*e);
  env.insert(env.end(), extra_env.begin(), extra_env.end());
  std::vector<char*> envp;
  envp.reserve(env.size() + 1);
  for (std::string& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  const std::string exe = self_exe();
  std::string filter = "--gtest_filter=" + test;
  std::vector<char*> argv{const_cast<char*>(exe.c_str()), filter.data(), nullptr};
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

int wait_exit(pid_t pid) {
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

const char* env(const char* name) { return std::getenv(name); }

std::atomic<bool> g_helper_stop{false};

// The child worker: announces itself every 0.25 s until SIGTERM (a clean exit), SIGKILL, its
// parent going or 30 s.
TEST(DdsHelper, WorkerProcess) {
  if (!env("SPRAYPLAN_DDS_HELPER_DOMAIN")) GTEST_SKIP() << "child process entry point";
  eprosima::fastrtps::LibrarySettingsAttributes s;
  s.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(s);
  DdsOptions o;
  o.domain_id = std::atoi(env("SPRAYPLAN_DDS_HELPER_DOMAIN"));
  const std::string id = env("SPRAYPLAN_DDS_HELPER_WORKER_ID");
  ::signal(SIGTERM, [](int) { g_helper_stop = true; });
  auto w = make_dds_worker_transport(o, id);
  if (const char* ready = env("SPRAYPLAN_DDS_HELPER_READY")) std::ofstream(ready) << getpid();
  // SPRAYPLAN_DDS_HELPER_PERIOD_MS=0: back to back, so its readers' transport is always busy.
  const char* period = env("SPRAYPLAN_DDS_HELPER_PERIOD_MS");
  const auto pause = std::chrono::milliseconds(period ? std::atoi(period) : 250);
  const pid_t parent = getppid();
  const auto t0 = Clock::now();
  while (!g_helper_stop && since(t0) < 30 && getppid() == parent) {
    w->publish_status(make_status(id));
    std::this_thread::sleep_for(pause);
  }
}

// The child coordinator: publishes one job and its task, then waits for SIGKILL (or 30 s).
TEST(DdsHelper, CoordinatorProcess) {
  if (!env("SPRAYPLAN_DDS_HELPER_COORDINATOR_DOMAIN")) GTEST_SKIP() << "child process entry point";
  eprosima::fastrtps::LibrarySettingsAttributes s;
  s.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(s);
  DdsOptions o;
  o.domain_id = std::atoi(env("SPRAYPLAN_DDS_HELPER_COORDINATOR_DOMAIN"));
  o.participant_lease_s = 3;  // so that its death is noticed within seconds
  auto c = make_dds_coordinator_transport(o);
  c->publish_job(make_job("orphan"));
  c->publish_task(make_task("orphan", 0, 100));
  const pid_t parent = getppid();
  const auto t0 = Clock::now();
  while (since(t0) < 30 && getppid() == parent) std::this_thread::sleep_for(100ms);
}

// The child that watches for one worker as a restarted coordinator would: exit 0 once that worker
// is alive in its workers() (within 10 s), 1 if not. With a ready file it writes the file once it
// has seen the worker and stays until SIGKILL, its parent going or 30 s.
TEST(DdsHelper, CoordinatorSeesWorker) {
  if (!env("SPRAYPLAN_DDS_HELPER_WATCH_DOMAIN")) GTEST_SKIP() << "child process entry point";
  eprosima::fastrtps::LibrarySettingsAttributes s;
  s.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(s);
  DdsOptions o;
  o.domain_id = std::atoi(env("SPRAYPLAN_DDS_HELPER_WATCH_DOMAIN"));
  const std::string id = env("SPRAYPLAN_DDS_HELPER_WATCH_WORKER");
  auto c = make_dds_coordinator_transport(o);
  const auto t0 = Clock::now();
  bool seen = false;
  while (!seen && since(t0) < 10) {
    for (const WorkerInfo& w : c->workers()) seen |= w.alive && w.status.worker_id == id;
    if (!seen) std::this_thread::sleep_for(20ms);
  }
  ASSERT_TRUE(seen) << "worker " << id << " not seen within 10 s";
  const char* ready = env("SPRAYPLAN_DDS_HELPER_READY");
  if (!ready) return;
  std::ofstream(ready) << getpid();
  const pid_t parent = getppid();
  while (since(t0) < 30 && getppid() == parent) std::this_thread::sleep_for(100ms);
}

// The child that runs the job service's endpoints from a plant's profile file whose
// <data_writer profile_name="sprayplan/job_result"> says VOLATILE (exit 0: the override took).
TEST(DdsHelper, ServiceQosFromProfile) {
  if (!env("SPRAYPLAN_DDS_HELPER_QOS_PROFILE")) GTEST_SKIP() << "child process entry point";
  eprosima::fastrtps::LibrarySettingsAttributes s;
  s.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(s);
  DdsOptions o = options(23);
  o.profile_file = env("SPRAYPLAN_DDS_HELPER_QOS_PROFILE");
  ServiceEndpoint service(o, ServiceEndpoint::Role::kService);
  EXPECT_EQ(service.overridden_qos(), std::vector<std::string>{"sprayplan/job_result writer"});
  JobProgress p;
  p.job_id = "late";
  service.publish_progress(p);
  JobResult r;
  r.job_id = "late";
  service.publish_result(r);
  ServiceEndpoint client(o, ServiceEndpoint::Role::kClient);                        // joins after both were written
  EXPECT_TRUE(eventually([&] { return client.progress().count("late") > 0; }, 5));  // durable (code QoS)
  std::this_thread::sleep_for(1s);
  EXPECT_FALSE(client.result("late").has_value());  // VOLATILE from the profile: nothing for late readers
}

// The child that loads one profile file (exit 0: loads and has the participant profile).
TEST(DdsHelper, LoadProfile) {
  if (!env("SPRAYPLAN_DDS_HELPER_PROFILE")) GTEST_SKIP() << "child process entry point";
  auto* f = fdds::DomainParticipantFactory::get_instance();
  ASSERT_EQ(f->load_XML_profiles_file(env("SPRAYPLAN_DDS_HELPER_PROFILE")), ReturnCode_t::RETCODE_OK);
  fdds::DomainParticipantQos q;
  ASSERT_EQ(f->get_participant_qos_from_profile("sprayplan_participant", q), ReturnCode_t::RETCODE_OK);
  EXPECT_FALSE(q.transport().use_builtin_transports);
  EXPECT_LE(q.wire_protocol().builtin.discovery_config.leaseDuration.seconds, 2);
}

// The child that creates a transport from a broken profile file (exit 0: environment_error).
TEST(DdsHelper, BrokenProfileFails) {
  if (!env("SPRAYPLAN_DDS_HELPER_BROKEN_PROFILE")) GTEST_SKIP() << "child process entry point";
  DdsOptions o = options(0);
  o.profile_file = env("SPRAYPLAN_DDS_HELPER_BROKEN_PROFILE");
  try {
    make_dds_worker_transport(o, "w");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kEnvironment);
    EXPECT_NE(std::string(e.what()).find(o.profile_file), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------

TEST_F(DdsTransport, OptionsAndFactoryErrors) {
  std::string why;
  EXPECT_TRUE(DdsOptions{}.validate(&why)) << why;
  DdsOptions o = options(0);
  o.domain_id = 233;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("233"), std::string::npos);
  o.domain_id = -1;
  EXPECT_FALSE(o.validate(&why));
  o = options(0);
  o.lease_s = 0;
  EXPECT_FALSE(o.validate(&why));
  o = options(0);
  o.domain_id = 240;
  try {
    make_dds_coordinator_transport(o);
    ADD_FAILURE() << "domain 240 accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kEnvironment);
    EXPECT_NE(std::string(e.what()).find("0-232"), std::string::npos) << e.what();
  }
  o = options(0);
  o.profile_file = "/nonexistent/sprayplan.xml";
  try {
    make_dds_worker_transport(o, "w");
    ADD_FAILURE() << "missing profile accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kEnvironment);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/sprayplan.xml"), std::string::npos) << e.what();
  }
  // The built-in profile is the localhost one.
  const std::string& xml = dds_localhost_profile_xml();
  EXPECT_NE(xml.find("<useBuiltinTransports>false</useBuiltinTransports>"), std::string::npos);
  EXPECT_NE(xml.find("<address>127.0.0.1</address>"), std::string::npos);
  EXPECT_NE(xml.find("<metatrafficUnicastLocatorList>"), std::string::npos);
  EXPECT_EQ(xml.find("MulticastLocatorList>"), std::string::npos);
}

TEST_F(DdsTransport, DeployProfilesParse) {
  const std::string dir = std::string(SPRAYPLAN_SOURCE_DIR) + "/deploy/profiles/";
  for (const char* name : {"localhost.xml", "localhost-udp.xml", "lan.xml", "discovery-server.xml"}) {
    const pid_t pid = spawn_helper("DdsHelper.LoadProfile", {"SPRAYPLAN_DDS_HELPER_PROFILE=" + dir + name});
    ASSERT_GT(pid, 0);
    EXPECT_EQ(wait_exit(pid), 0) << name;
  }
  const std::string broken = std::string(SPRAYPLAN_TEST_TMP_DIR) + "/broken-profile.xml";
  std::filesystem::create_directories(SPRAYPLAN_TEST_TMP_DIR);
  std::ofstream(broken) << "<dds><profiles><participant profile_name=\"sprayplan_participant\"><rtps>";
  const pid_t pid = spawn_helper("DdsHelper.BrokenProfileFails", {"SPRAYPLAN_DDS_HELPER_BROKEN_PROFILE=" + broken});
  ASSERT_GT(pid, 0);
  EXPECT_EQ(wait_exit(pid), 0);
}

TEST_F(DdsTransport, JobTaskAssignmentResultRoundTrip) {
  auto coord = make_dds_coordinator_transport(options(1));
  auto worker = make_dds_worker_transport(options(1), "w1");
  RawDds raw(options(1).domain_id);
  fdds::DataReader* job_status =
      raw.reader(raw.topic("sprayplan/job_status", new sprayplan::dds::JobStatusPubSubType()));

  worker->publish_status(make_status("w1", WorkerState::kBusy));
  ASSERT_TRUE(eventually([&] { return worker_alive(*coord, "w1"); }, 5));
  expect_same(find_worker(*coord, "w1")->status, make_status("w1", WorkerState::kBusy));

  const JobDescription job = make_job("job-a");
  const PatchTask task = make_task("job-a", 2, 500);
  coord->publish_job(job);
  coord->publish_task(task);
  coord->publish_assignment({"job-a", 2, "w1", 2});
  coord->publish_assignment({"job-a", 1, "someone-else", 0});  // not for w1

  const auto a = worker->wait_assignment(5s);
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->job_id, "job-a");
  EXPECT_EQ(a->patch_id, 2);
  EXPECT_EQ(a->worker_id, "w1");
  EXPECT_EQ(a->attempt, 2);
  EXPECT_FALSE(worker->wait_assignment(300ms).has_value());
  ASSERT_TRUE(eventually([&] { return worker->job("job-a") && worker->task("job-a", 2); }, 5));
  expect_same(*worker->job("job-a"), job);
  expect_same(*worker->task("job-a", 2), task);
  EXPECT_EQ(worker->task("job-a", 1), nullptr);
  EXPECT_EQ(worker->job("job-b"), nullptr);
  EXPECT_FALSE(worker->job_ended("job-a"));

  const PatchResult sent = make_result("job-a", 2, "w1");
  worker->publish_result(sent);
  PatchResult failed;
  failed.job_id = "job-a";
  failed.patch_id = 0;
  failed.worker_id = "w1";
  failed.ok = false;
  failed.error = "visibility: no EGL display";
  worker->publish_result(failed);
  std::vector<PatchResult> got;
  const auto t0 = Clock::now();
  while (got.size() < 2 && since(t0) < 5)
    if (auto r = coord->wait_result(1s)) got.push_back(*r);
  ASSERT_EQ(got.size(), 2u);
  if (got[0].patch_id != 2) std::swap(got[0], got[1]);
  expect_same(got[0], sent);
  expect_same(got[1], failed);

  // A result for a job this coordinator never published is not handed out.
  worker->publish_result(make_result("job-of-another-coordinator", 0, "w1"));
  EXPECT_FALSE(coord->wait_result(300ms).has_value());

  JobStatus st;
  st.job_id = "job-a";
  st.state = JobState::kRunning;
  st.phase = "patches";
  st.patches_total = 3;
  st.patches_done = 1;
  st.objective = 0.5;
  st.message = "running";
  coord->publish_status(st);
  sprayplan::dds::JobStatus s;
  fdds::SampleInfo info;
  ASSERT_TRUE(eventually([&] { return job_status->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK; }, 5));
  JobStatus back;
  std::string why;
  ASSERT_TRUE(from_dds(s, &back, &why)) << why;
  EXPECT_EQ(back.job_id, st.job_id);
  EXPECT_EQ(back.state, st.state);
  EXPECT_EQ(back.phase, st.phase);
  EXPECT_EQ(back.patches_total, st.patches_total);
  EXPECT_EQ(back.patches_done, st.patches_done);
  EXPECT_EQ(back.objective, st.objective);
  EXPECT_EQ(back.message, st.message);

  EXPECT_EQ(coord->rejected(), 0);
  EXPECT_EQ(worker->rejected(), 0);
  // Invalid outgoing messages are refused before they reach the wire.
  PatchTask bad = task;
  bad.target_mm.resize(3);
  EXPECT_THROW(coord->publish_task(bad), std::invalid_argument);
  PatchTask empty_interval = task;
  empty_interval.levels[0].distance_lo_mm[0] = 70;  // above its hi: a gun that cannot exist
  EXPECT_THROW(coord->publish_task(empty_interval), std::invalid_argument);
}

TEST_F(DdsTransport, LateWorkerGetsJobTasksAndAssignment) {
  auto coord = make_dds_coordinator_transport(options(2));
  const JobDescription job = make_job("job-late");
  coord->publish_job(job);
  // More instances than Fast DDS's default limit of 10.
  constexpr int kPatches = 24;
  for (int p = 0; p < kPatches; ++p) coord->publish_task(make_task("job-late", p, 50 + p));
  for (int p = 0; p < kPatches; ++p) coord->publish_assignment({"job-late", p, p % 2 ? "late" : "other", 0});
  coord->publish_assignment({"job-late", 3, "other", 1});  // supersedes the attempt 0 to "late"

  auto worker = make_dds_worker_transport(options(2), "late");
  ASSERT_TRUE(eventually(
      [&] {
        for (int p = 0; p < kPatches; ++p)
          if (!worker->task("job-late", p)) return false;
        return worker->job("job-late") != nullptr;
      },
      5));
  expect_same(*worker->job("job-late"), job);
  for (int p = 0; p < kPatches; ++p) expect_same(*worker->task("job-late", p), make_task("job-late", p, 50 + p));
  std::set<int> patches;
  while (auto a = worker->wait_assignment(500ms)) {
    EXPECT_EQ(a->worker_id, "late");
    patches.insert(a->patch_id);
  }
  std::set<int> expected;
  for (int p = 1; p < kPatches; p += 2)
    if (p != 3) expected.insert(p);
  EXPECT_EQ(patches, expected);
}

TEST_F(DdsTransport, ThirtyMegabyteTask) {
  auto coord = make_dds_coordinator_transport(options(3));
  auto worker = make_dds_worker_transport(options(3), "big");
  worker->publish_status(make_status("big"));
  ASSERT_TRUE(eventually([&] { return worker_alive(*coord, "big"); }, 5));
  // 69 bytes a sample: 450,000 samples ≈ 31 MB, plus guns.
  const PatchTask task = make_task("job-big", 0, 450000, 2000);
  coord->publish_job(make_job("job-big"));
  const auto t0 = Clock::now();
  coord->publish_task(task);
  const double publish_s = since(t0);
  ASSERT_TRUE(eventually([&] { return worker->task("job-big", 0) != nullptr; }, 20));
  const double arrive_s = since(t0);
  std::printf("30 MB task: publish %.3f s, in the worker's hands after %.3f s\n", publish_s, arrive_s);
  expect_same(*worker->task("job-big", 0), task);
}

TEST_F(DdsTransport, InvalidSamplesAreDroppedAndCounted) {
  auto coord = make_dds_coordinator_transport(options(4));
  auto worker = make_dds_worker_transport(options(4), "w4");
  coord->publish_job(make_job("job-x"));
  RawDds raw(options(4).domain_id);
  fdds::DataWriter* results = raw.writer(raw.topic("sprayplan/result", new sprayplan::dds::PatchResultPubSubType()));
  fdds::DataWriter* tasks = raw.writer(raw.topic("sprayplan/task", new sprayplan::dds::PatchTaskPubSubType()));
  // A worker reads only the tasks it asks for: asking opens its reader of patch 0.
  EXPECT_EQ(worker->task("job-x", 0), nullptr);
  ASSERT_TRUE(eventually([&] { return matched(results) && matched(tasks); }, 5));

  sprayplan::dds::PatchResult r = to_dds(make_result("job-x", 0, "w4"));
  r.distance_mm().pop_back();  // 3 guns, 2 distances
  ASSERT_TRUE(results->write(&r));
  sprayplan::dds::PatchResult v = to_dds(make_result("job-x", 1, "w4"));
  v.protocol_version(99);
  ASSERT_TRUE(results->write(&v));
  sprayplan::dds::PatchTask t = to_dds(make_task("job-x", 0, 10));
  t.sample_position().pop_back();  // not a multiple of 3
  ASSERT_TRUE(tasks->write(&t));

  EXPECT_TRUE(eventually([&] { return coord->rejected() == 2 && worker->rejected() == 1; }, 5))
      << coord->rejected() << " " << worker->rejected();
  EXPECT_FALSE(coord->wait_result(200ms).has_value());
  EXPECT_EQ(worker->task("job-x", 0), nullptr);
  // A valid one still passes.
  sprayplan::dds::PatchResult ok = to_dds(make_result("job-x", 2, "w4"));
  ASSERT_TRUE(results->write(&ok));
  const auto got = coord->wait_result(5s);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->patch_id, 2);
}

TEST_F(DdsTransport, AWorkerHoldsOnlyTheTasksItAsksForUntilItsResult) {
  // Issue 11, item 5: a worker's memory follows its own patches, not the job's.
  auto coord = make_dds_coordinator_transport(options(17));
  auto worker = make_dds_worker_transport(options(17), "only");
  coord->publish_job(make_job("job-own"));
  for (int p = 0; p < 4; ++p) coord->publish_task(make_task("job-own", p, 200));
  coord->publish_task(make_task("job-other", 2, 50));  // the same patch of another job
  ASSERT_TRUE(eventually([&] { return worker->task("job-own", 2) != nullptr; }, 10));
  const auto t = worker->task("job-own", 2);
  EXPECT_EQ(t->patch_id, 2);
  EXPECT_EQ(t->sample_ids.size(), 200u);
  std::this_thread::sleep_for(300ms);  // anything else would have arrived by now
  EXPECT_EQ(worker->held_tasks(), 1u);
  EXPECT_EQ(worker->task("job-own", 0), nullptr) << "a task never asked for is not held";
  ASSERT_TRUE(eventually([&] { return worker->task("job-own", 0) != nullptr; }, 10));
  EXPECT_EQ(worker->held_tasks(), 2u);
  // Its result written, a task is let go; asked for again (a newer attempt), it comes back.
  worker->publish_result(make_result("job-own", 2, "only"));
  EXPECT_EQ(worker->held_tasks(), 1u);
  ASSERT_TRUE(eventually([&] { return worker->task("job-own", 2) != nullptr; }, 10));
  EXPECT_EQ(worker->task("job-own", 2)->sample_ids.size(), 200u);
}

TEST_F(DdsTransport, DestroyedWorkerIsSeenDead) {
  auto coord = make_dds_coordinator_transport(options(5));
  auto worker = make_dds_worker_transport(options(5), "w5");
  worker->publish_status(make_status("w5"));
  ASSERT_TRUE(eventually([&] { return worker_alive(*coord, "w5"); }, 5));
  coord->workers();  // the caller has seen the current set
  std::thread later([&] {
    std::this_thread::sleep_for(200ms);
    worker.reset();
  });
  const auto t0 = Clock::now();
  // wait_result wakes when the worker set changes.
  EXPECT_FALSE(coord->wait_result(10s).has_value());
  const double woke_s = since(t0);
  later.join();
  EXPECT_LT(woke_s, 3.2);
  EXPECT_TRUE(eventually([&] { return !worker_alive(*coord, "w5"); }, 3));
  ASSERT_TRUE(find_worker(*coord, "w5").has_value());  // still listed, not alive
  std::printf("destroyed worker: coordinator woke after %.3f s (0.2 s of it before the destroy)\n", woke_s);
}

TEST_F(DdsTransport, KilledWorkerProcessIsSeenDead) {
  auto coord = make_dds_coordinator_transport(options(6));
  const pid_t child = spawn_helper(
      "DdsHelper.WorkerProcess",
      {"SPRAYPLAN_DDS_HELPER_DOMAIN=" + std::to_string(options(6).domain_id), "SPRAYPLAN_DDS_HELPER_WORKER_ID=killed"});
  ASSERT_GT(child, 0);
  ASSERT_TRUE(eventually([&] { return worker_alive(*coord, "killed"); }, 10));
  coord->workers();
  ::kill(child, SIGKILL);
  const auto t0 = Clock::now();
  wait_exit(child);
  bool woke = false;
  while (!woke && since(t0) < 5) woke = !coord->wait_result(5s).has_value() && !worker_alive(*coord, "killed");
  const double dead_s = since(t0);
  EXPECT_TRUE(woke);
  EXPECT_LT(dead_s, 3.0);
  EXPECT_GT(dead_s, 0.5);  // noticed by the lease, not by a goodbye
  std::printf("SIGKILLed worker: alive = false after %.3f s (lease 2 s)\n", dead_s);
  // The killed process leaves its shared-memory files; remove the stale ones.
  if (std::filesystem::exists("/usr/bin/fastdds")) (void)std::system("fastdds shm clean >/dev/null 2>&1");
}

// Unicast discovery reaches the participant ids 0 .. maxInitialPeersRange-1 of the host. The
// coordinator starts last here, so it gets participant id 8: with Fast DDS's default range of 4
// it would find workers 0-3 only (checked by hand: this test then fails).
TEST_F(DdsTransport, CoordinatorStartedAfterEightWorkerProcessesFindsThemAll) {
  const std::string dir = std::string(SPRAYPLAN_TEST_TMP_DIR) + "/dds-ready-" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::vector<pid_t> children;
  children.reserve(8);
  for (int i = 0; i < 8; ++i)
    children.push_back(
        spawn_helper("DdsHelper.WorkerProcess", {"SPRAYPLAN_DDS_HELPER_DOMAIN=" + std::to_string(options(7).domain_id),
                                                 "SPRAYPLAN_DDS_HELPER_WORKER_ID=proc" + std::to_string(i),
                                                 "SPRAYPLAN_DDS_HELPER_READY=" + dir + "/" + std::to_string(i)}));
  const bool ready = eventually(
      [&] {
        return std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()) == 8;
      },
      10);
  std::unique_ptr<CoordinatorTransport> coord;
  bool all = false;
  if (ready) {
    coord = make_dds_coordinator_transport(options(7));
    all = eventually(
        [&] {
          int alive = 0;
          for (const WorkerInfo& w : coord->workers()) alive += w.alive;
          return alive == 8;
        },
        10);
  }
  for (pid_t c : children) ::kill(c, SIGTERM);
  for (pid_t c : children) wait_exit(c);
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(ready) << "the worker processes did not start";
  EXPECT_TRUE(all) << coord->workers().size() << " workers found";
}

TEST_F(DdsTransport, EndJobDisposesOnTheWorkers) {
  auto coord = make_dds_coordinator_transport(options(8));
  auto worker = make_dds_worker_transport(options(8), "w8");
  coord->publish_job(make_job("job-e"));
  coord->publish_task(make_task("job-e", 0, 100));
  coord->publish_task(make_task("job-e", 1, 100));
  coord->publish_assignment({"job-e", 0, "w8", 0});
  ASSERT_TRUE(eventually([&] { return worker->job("job-e") && worker->task("job-e", 1); }, 5));
  ASSERT_TRUE(worker->wait_assignment(5s).has_value());
  worker->publish_result(make_result("job-e", 0, "w8"));
  ASSERT_TRUE(coord->wait_result(5s).has_value());
  EXPECT_FALSE(worker->job_ended("job-e"));

  coord->end_job("job-e");
  EXPECT_TRUE(eventually([&] { return worker->job_ended("job-e"); }, 3));
  EXPECT_EQ(worker->job("job-e"), nullptr);
  EXPECT_EQ(worker->task("job-e", 0), nullptr);
  EXPECT_EQ(worker->task("job-e", 1), nullptr);
  EXPECT_FALSE(worker->job_ended("job-f"));
  // A late result of the ended job is not handed out.
  worker->publish_result(make_result("job-e", 1, "w8"));
  EXPECT_FALSE(coord->wait_result(300ms).has_value());

  {
    // A worker that starts after end_job learns that the job ended (the disposal is durable)
    // and gets none of its data.
    auto late = make_dds_worker_transport(options(8), "late8");
    EXPECT_TRUE(eventually([&] { return late->job_ended("job-e"); }, 3));
    EXPECT_EQ(late->job("job-e"), nullptr);
    EXPECT_EQ(late->task("job-e", 0), nullptr);
    EXPECT_FALSE(late->wait_assignment(200ms).has_value());
  }
  // The same id published again is a new job.
  coord->publish_job(make_job("job-e"));
  EXPECT_TRUE(eventually([&] { return !worker->job_ended("job-e") && worker->job("job-e"); }, 3));
}

// Red team: both workers SIGSTOP'd for 5 s were never counted alive again after SIGCONT.
TEST_F(DdsTransport, AStoppedWorkerProcessIsAliveAgainAfterItResumes) {
  auto coord = make_dds_coordinator_transport(options(20));
  const pid_t child =
      spawn_helper("DdsHelper.WorkerProcess", {"SPRAYPLAN_DDS_HELPER_DOMAIN=" + std::to_string(options(20).domain_id),
                                               "SPRAYPLAN_DDS_HELPER_WORKER_ID=sleeper"});
  ASSERT_GT(child, 0);
  ASSERT_TRUE(eventually([&] { return worker_alive(*coord, "sleeper"); }, 10));
  ::kill(child, SIGSTOP);
  const bool lost = eventually([&] { return !worker_alive(*coord, "sleeper"); }, 6);
  std::this_thread::sleep_for(1500ms);  // stopped ~3.5 s: past the liveliness lease, within the participant's
  ::kill(child, SIGCONT);
  const auto t0 = Clock::now();
  const bool back = eventually([&] { return worker_alive(*coord, "sleeper"); }, 8);
  const double back_s = since(t0);
  ::kill(child, SIGKILL);
  wait_exit(child);
  EXPECT_TRUE(lost);
  EXPECT_TRUE(back);
  std::printf("SIGSTOP'd worker: lost, then alive again %.3f s after SIGCONT\n", back_s);
  if (std::filesystem::exists("/usr/bin/fastdds")) (void)std::system("fastdds shm clean >/dev/null 2>&1");
}

// Red team: a worker's own --lease 3600 decided how long its death went unnoticed.
TEST_F(DdsTransport, AWorkerOfferingALongerLeaseThanTheCoordinatorsBoundIsNotUsed) {
  DdsOptions co = options(21);
  co.max_worker_lease_s = 5;
  auto coord = make_dds_coordinator_transport(co);
  DdsOptions lazy = options(21);
  lazy.lease_s = 60;
  auto long_lease = make_dds_worker_transport(lazy, "long-lease");
  auto short_lease = make_dds_worker_transport(options(21), "short-lease");
  long_lease->publish_status(make_status("long-lease"));
  short_lease->publish_status(make_status("short-lease"));
  ASSERT_TRUE(eventually([&] { return worker_alive(*coord, "short-lease"); }, 5));
  std::this_thread::sleep_for(1s);
  long_lease->publish_status(make_status("long-lease"));
  EXPECT_FALSE(eventually([&] { return find_worker(*coord, "long-lease").has_value(); }, 1.5));
  std::string why;
  co.max_worker_lease_s = 61;
  EXPECT_FALSE(co.validate(&why));
  EXPECT_NE(why.find("max_worker_lease_s"), std::string::npos) << why;
}

// Red team: after the coordinator died, workers kept the dead job's data in memory for good.
TEST_F(DdsTransport, AKilledCoordinatorsJobDataIsDroppedByTheWorkers) {
  auto worker = make_dds_worker_transport(options(22), "w11");
  const pid_t child = spawn_helper("DdsHelper.CoordinatorProcess", {"SPRAYPLAN_DDS_HELPER_COORDINATOR_DOMAIN=" +
                                                                    std::to_string(options(22).domain_id)});
  ASSERT_GT(child, 0);
  ASSERT_TRUE(eventually([&] { return worker->job("orphan") && worker->task("orphan", 0); }, 10));
  ::kill(child, SIGKILL);
  wait_exit(child);
  const auto t0 = Clock::now();
  EXPECT_TRUE(eventually([&] { return !worker->job("orphan") && !worker->task("orphan", 0); }, 8));
  std::printf("killed coordinator: its job's data dropped by the worker after %.3f s (its participant lease 3 s)\n",
              since(t0));
  EXPECT_FALSE(worker->job_ended("orphan"));  // not ended: a coordinator that comes back may resume it
  if (std::filesystem::exists("/usr/bin/fastdds")) (void)std::system("fastdds shm clean >/dev/null 2>&1");
}

// The flake of Service.KilledMidJobAndRestarted... (one run in five, under load), made certain:
// a coordinator is SIGKILLed while a worker writes to it back to back (its transport is busy at
// the kill), restarted 3 s later (sprayplan-serve@.service's RestartSec) after `fastdds shm
// clean`, and must hear the worker that outlived it. Over Fast DDS 2.9's shared memory it never
// did (4 runs of 4): the worker's transport keeps the killed process's port open by number, the
// restart recreates the port (same participant id, same number) as a new segment, and the worker
// goes on writing into the old, unlinked one (deploy/profiles/localhost.xml says more).
TEST_F(DdsTransport, ACoordinatorRestartedAfterAKillHearsTheWorkerThatOutlivedIt) {
  const std::string domain = std::to_string(options(9).domain_id);
  const std::string ready = std::string(SPRAYPLAN_TEST_TMP_DIR) + "/dds-restart-ready-" + std::to_string(getpid());
  std::filesystem::create_directories(SPRAYPLAN_TEST_TMP_DIR);
  std::filesystem::remove(ready);
  const pid_t worker = spawn_helper("DdsHelper.WorkerProcess",
                                    {"SPRAYPLAN_DDS_HELPER_DOMAIN=" + domain, "SPRAYPLAN_DDS_HELPER_WORKER_ID=outliver",
                                     "SPRAYPLAN_DDS_HELPER_PERIOD_MS=0"});
  ASSERT_GT(worker, 0);
  const pid_t first = spawn_helper("DdsHelper.CoordinatorSeesWorker", {"SPRAYPLAN_DDS_HELPER_WATCH_DOMAIN=" + domain,
                                                                       "SPRAYPLAN_DDS_HELPER_WATCH_WORKER=outliver",
                                                                       "SPRAYPLAN_DDS_HELPER_READY=" + ready});
  ASSERT_GT(first, 0);
  const bool heard = eventually([&] { return std::filesystem::exists(ready); }, 15);
  ::kill(first, SIGKILL);
  wait_exit(first);
  std::filesystem::remove(ready);
  std::this_thread::sleep_for(3s);
  if (std::filesystem::exists("/usr/bin/fastdds")) (void)std::system("fastdds shm clean >/dev/null 2>&1");
  const auto t0 = Clock::now();
  const pid_t second = spawn_helper("DdsHelper.CoordinatorSeesWorker", {"SPRAYPLAN_DDS_HELPER_WATCH_DOMAIN=" + domain,
                                                                        "SPRAYPLAN_DDS_HELPER_WATCH_WORKER=outliver"});
  ASSERT_GT(second, 0);
  const int rc = wait_exit(second);
  const double seen_s = since(t0);
  ::kill(worker, SIGTERM);
  wait_exit(worker);
  ASSERT_TRUE(heard) << "the first coordinator never saw the worker";
  ASSERT_EQ(rc, 0) << "the restarted coordinator did not hear the worker within 10 s";
  std::printf("restarted coordinator: the worker that outlived its predecessor seen after %.3f s (start-up included)\n",
              seen_s);
}

// A plant's XML overrides a plant-facing topic's QoS by profile name (deploy/README.md).
TEST_F(DdsTransport, APlantProfileOverridesTheServiceTopicsQosByName) {
  const std::string path = std::string(SPRAYPLAN_TEST_TMP_DIR) + "/plant-qos.xml";
  std::filesystem::create_directories(SPRAYPLAN_TEST_TMP_DIR);
  std::string xml = dds_localhost_profile_xml();
  const std::string end = "</profiles>";
  ASSERT_NE(xml.find(end), std::string::npos);
  xml.insert(xml.find(end),
             "<data_writer profile_name=\"sprayplan/job_result\"><qos><durability><kind>VOLATILE</kind>"
             "</durability></qos></data_writer>\n");
  std::ofstream(path) << xml;
  const pid_t child = spawn_helper("DdsHelper.ServiceQosFromProfile", {"SPRAYPLAN_DDS_HELPER_QOS_PROFILE=" + path});
  ASSERT_GT(child, 0);
  EXPECT_EQ(wait_exit(child), 0);
}

}  // namespace
}  // namespace sprayplan::dist
