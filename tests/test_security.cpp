// DDS-Security (issue 10): deploy/security/make-pki.sh, `--security DIR` on the DDS commands, and
// what an outsider on the same domain gets: nothing. Processes on private domains (211-217) with
// the built-in localhost-only profile (and the UDP-only one for the wire capture); CTest runs
// these (SecureDds.*) as one entry inside a loopback-only network namespace (run_in_netns.sh).
//
// The outsiders: a plain participant (no certificates); one from another cell (a PKI made by
// the same script, so the same names, other CAs); and one with a stolen worker identity (the
// cell's genuine certificate and key) but permissions it signed itself, granting every topic.
// The forger (tests/dds_forger.cpp) sends results of the right shape with every time 0: the
// plain control shows that they do reach a plain job's cover.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <thread>

#include "child_process.h"
#include "cli_runner.h"
#include "dds_participant.h"
#include "sprayplan/mesh_io.h"
#include "sprayplanPubSubTypes.h"

namespace sprayplan {
namespace {

using test::Process;
namespace fs = std::filesystem;
using nlohmann::json;

const std::string kMakePki = std::string(SPRAYPLAN_SOURCE_DIR) + "/deploy/security/make-pki.sh";

int sh(const std::string& cmd) {
  const int raw = std::system(cmd.c_str());
  return WIFEXITED(raw) ? WEXITSTATUS(raw) : 128;
}

std::string files_digest(const std::string& dir) {
  std::string all;
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) all += f.string() + "\n" + test::slurp(f.string()) + "\n";
  return all;
}

class SecureDds : public ::testing::Test {
 protected:
  /// The cell's PKI, another cell's, and the stolen-identity folder: made once for the suite.
  static void SetUpTestSuite() {
    root_ = test::scratch_dir("security-pki");
    fs::remove_all(root_);
    fs::create_directories(root_);
    ASSERT_EQ(sh(kMakePki + " " + root_ + "/cell >" + root_ + "/cell.log 2>&1"), 0) << test::slurp(root_ + "/cell.log");
    ASSERT_EQ(sh(kMakePki + " " + root_ + "/other >" + root_ + "/other.log 2>&1"), 0);
    // The thief: the cell's worker-1 certificate and key, with a permissions CA, governance and
    // permissions of its own that grant worker-1 every topic.
    const std::string st = root_ + "/stolen";
    fs::create_directories(st);
    for (const char* f : {"identity_ca.pem", "cert.pem", "key.pem"})
      fs::copy_file(root_ + "/cell/worker-1/" + f, st + "/" + f);
    for (const char* f : {"permissions_ca.pem", "governance.p7s"})
      fs::copy_file(root_ + "/other/worker-1/" + f, st + "/" + f);
    std::string xml = test::slurp(root_ + "/other/worker-1/permissions.xml");
    for (const char* t : {"sprayplan/result", "sprayplan/job<"}) {
      const auto at = xml.find(t);
      ASSERT_NE(at, std::string::npos);
      xml.replace(at, std::string(t).size(), std::string(t).back() == '<' ? "*<" : "*");
    }
    std::ofstream(st + "/rogue-permissions.xml") << xml;
    ASSERT_EQ(
        sh("openssl smime -sign -text -in " + st + "/rogue-permissions.xml -out " + st + "/permissions.p7s -signer " +
           root_ + "/other/ca/permissions_ca.pem -inkey " + root_ + "/other/ca/permissions_ca.key"),
        0);
  }

  void SetUp() override {
    dir_ = test::scratch_dir(std::string("sec-") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    ASSERT_EQ(test::run_cli("generate plane --edge-length 5 -o " + dir_ + "/plane.ply", dir_).status, 0);
  }
  void TearDown() override {
    procs_.clear();
    if (fs::exists("/usr/bin/fastdds")) (void)std::system("fastdds shm clean >/dev/null 2>&1");
  }

  static std::string cell(const std::string& who) { return root_ + "/cell/" + who; }
  static std::vector<std::string> job() {
    return {"--sample-spacing", "6", "--gun-spacing",    "6",  "--levels",       "2", "--max-iterations", "60",
            "--wls-rounds",     "1", "--wls-iterations", "30", "--dense-factor", "0", "--patches",        "2"};
  }
  static std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  }
  static std::vector<std::string> secured(std::vector<std::string> a, const std::string& folder) {
    if (!folder.empty()) a.insert(a.end(), {"--security", folder});
    return a;
  }
  Process& start(const std::vector<std::string>& args, const std::string& log) {
    procs_.push_back(test::start(args, dir_ + "/" + log + ".log"));
    return *procs_.back();
  }
  Process& worker(int domain, const std::string& id, const std::string& folder,
                  const std::vector<std::string>& extra = {}) {
    return start(with(secured({"worker", "--domain", std::to_string(domain), "--id", id, "--threads", "1",
                               "--idle-exit", "120", "--log-level", "info"},
                              folder),
                      extra),
                 id);
  }
  Process& forger(const std::string& mode, int domain, const std::string& file, const std::string& folder,
                  const std::string& log, const std::vector<std::string>& extra = {}) {
    procs_.push_back(test::start_program(SPRAYPLAN_FORGER,
                                         with(secured({mode, "--domain", std::to_string(domain),
                                                       mode == "record" ? "--out" : "--in", file, "--seconds", "40"},
                                                      folder),
                                              extra),
                                         dir_ + "/" + log + ".log"));
    return *procs_.back();
  }
  /// The same job in-process: the cover every distributed run must give.
  std::string reference() {
    const std::string out = dir_ + "/reference";
    std::string cmd = "plan " + dir_ + "/plane.ply --workers 1 -q -o " + out;
    for (const std::string& s : job()) cmd += " " + s;
    EXPECT_EQ(test::run_cli(cmd, dir_).status, 0);
    return test::slurp(out + "/guns.csv");
  }
  json report(const std::string& out) const { return json::parse(test::slurp(dir_ + "/" + out + "/report.json")); }
  std::string log(const std::string& name) const { return test::slurp(dir_ + "/" + name + ".log"); }
  /// Stops a worker and returns its log (it says what it solved when it leaves).
  std::string stop(Process& p, const std::string& name) {
    ::kill(p.pid, SIGTERM);
    p.wait(20);
    return log(name);
  }

  static std::string root_;
  std::string dir_;
  std::vector<std::unique_ptr<Process>> procs_;
};
std::string SecureDds::root_;

TEST_F(SecureDds, MakePkiIsIdempotentKeepsKeysPrivateAndGrantsEachRoleItsTopics) {
  const std::string pki = dir_ + "/pki";
  ASSERT_EQ(sh(kMakePki + " --identity cam-3:worker " + pki + " >" + dir_ + "/first.log 2>&1"), 0) << log("first");
  const std::string before = files_digest(pki);
  // Again: nothing made, nothing changed.
  ASSERT_EQ(sh(kMakePki + " --identity cam-3:worker " + pki + " >" + dir_ + "/again.log 2>&1"), 0);
  EXPECT_EQ(log("again"), "");
  EXPECT_EQ(files_digest(pki), before);
  // Private keys 0600, folders 0700; every identity verifies against the identity CA and every
  // signed document against the permissions CA.
  for (const char* who : {"service", "coordinator", "worker-1", "worker-2", "client", "cam-3"}) {
    const std::string d = pki + "/" + who;
    EXPECT_EQ(fs::status(d + "/key.pem").permissions(), fs::perms::owner_read | fs::perms::owner_write) << who;
    EXPECT_EQ(fs::status(d).permissions(), fs::perms::owner_all) << who;
    EXPECT_EQ(sh("openssl verify -CAfile " + pki + "/ca/identity_ca.pem " + d + "/cert.pem >/dev/null 2>&1"), 0) << who;
    for (const char* doc : {"permissions.p7s", "governance.p7s"})
      EXPECT_EQ(sh("openssl smime -verify -text -CAfile " + pki + "/ca/permissions_ca.pem -in " + d + "/" + doc +
                   " >/dev/null 2>&1"),
                0)
          << who << " " << doc;
  }
  for (const char* k : {"identity_ca.key", "permissions_ca.key"})
    EXPECT_EQ(fs::status(pki + "/ca/" + k).permissions(), fs::perms::owner_read | fs::perms::owner_write) << k;
  // The roles' grants: the publish list, then the subscribe list.
  auto lists = [&](const std::string& who) {
    const std::string x = test::slurp(pki + "/" + who + "/permissions.xml");
    const auto p0 = x.find("<publish>"), p1 = x.find("</publish>"), s0 = x.find("<subscribe>"),
               s1 = x.find("</subscribe>");
    return std::make_pair(x.substr(p0, p1 - p0), x.substr(s0, s1 - s0));
  };
  auto has = [](const std::string& list, const std::string& topic) {
    return list.find("<topic>sprayplan/" + topic + "</topic>") != std::string::npos;
  };
  for (const char* w : {"worker-1", "cam-3"}) {
    const auto [pub, sub] = lists(w);
    EXPECT_TRUE(has(pub, "result") && has(pub, "worker_status")) << w;
    EXPECT_FALSE(has(pub, "task") || has(pub, "assignment") || has(pub, "job") || has(pub, "job_status")) << w;
    EXPECT_TRUE(has(sub, "job") && has(sub, "task") && has(sub, "assignment")) << w;
  }
  for (const char* c : {"coordinator", "service"}) {
    const auto [pub, sub] = lists(c);
    EXPECT_TRUE(has(pub, "job") && has(pub, "task") && has(pub, "assignment") && has(pub, "job_result")) << c;
    EXPECT_TRUE(has(sub, "result") && has(sub, "job_request")) << c;
  }
  const auto [cpub, csub] = lists("client");
  EXPECT_TRUE(has(cpub, "job_request") && has(cpub, "job_cancel"));
  EXPECT_FALSE(has(cpub, "task") || has(cpub, "result") || has(cpub, "job_result"));
  EXPECT_TRUE(has(csub, "job_progress") && has(csub, "job_result"));
  EXPECT_FALSE(has(csub, "job") || has(csub, "task"));
  // --renew issues one identity again (a new key and certificate) and leaves the rest.
  const std::string w2_key = test::slurp(pki + "/worker-2/key.pem"), w1_cert = test::slurp(pki + "/worker-1/cert.pem");
  ASSERT_EQ(sh(kMakePki + " --renew worker-2 " + pki + " >/dev/null 2>&1"), 0);
  EXPECT_NE(test::slurp(pki + "/worker-2/key.pem"), w2_key);
  EXPECT_EQ(test::slurp(pki + "/worker-1/cert.pem"), w1_cert);
  EXPECT_EQ(sh(kMakePki + " --identity x:painter " + pki + " >/dev/null 2>&1"), 2);
}

TEST_F(SecureDds, AMissingOrInvalidFileStopsEveryCommandWithExitFourAndOneLineNamingIt) {
  struct Case {
    std::string name, file;
    std::function<void(const std::string&)> spoil;
  };
  const std::vector<Case> cases{
      {"missing certificate", "cert.pem", [](const std::string& d) { fs::remove(d + "/cert.pem"); }},
      {"another identity's key", "key.pem",
       [](const std::string& d) {
         fs::copy_file(cell("worker-2") + "/key.pem", d + "/key.pem", fs::copy_options::overwrite_existing);
       }},
      {"certificate from another CA", "cert.pem",
       [](const std::string& d) {
         fs::copy_file(root_ + "/other/worker-1/cert.pem", d + "/cert.pem", fs::copy_options::overwrite_existing);
         fs::copy_file(root_ + "/other/worker-1/key.pem", d + "/key.pem", fs::copy_options::overwrite_existing);
       }},
      {"permissions edited after signing", "permissions.p7s",
       [](const std::string& d) {
         std::string t = test::slurp(d + "/permissions.p7s");
         t.replace(t.find("sprayplan/worker_status"), 23, "sprayplan/task         ");
         std::ofstream(d + "/permissions.p7s") << t;
       }},
      {"another identity's permissions", "permissions.p7s",
       [](const std::string& d) {
         fs::copy_file(cell("worker-2") + "/permissions.p7s", d + "/permissions.p7s",
                       fs::copy_options::overwrite_existing);
       }},
      {"governance not S/MIME", "governance.p7s",
       [](const std::string& d) { std::ofstream(d + "/governance.p7s") << "<dds/>\n"; }},
      {"key readable by all", "key.pem",
       [](const std::string& d) { fs::permissions(d + "/key.pem", fs::perms::others_read, fs::perm_options::add); }},
  };
  for (const Case& c : cases) {
    const std::string d = dir_ + "/bad";
    fs::remove_all(d);
    fs::copy(cell("worker-1"), d);
    c.spoil(d);
    const test::CliRun r = test::run_cli("worker --domain 211 --idle-exit 1 --security " + d, dir_);
    EXPECT_EQ(r.status, 4) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(d + "/" + c.file), std::string::npos) << c.name << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.name << ": " << r.err;
  }
  // Every DDS command checks it the same way.
  const std::string d = dir_ + "/bad";
  fs::remove_all(d);
  fs::copy(cell("client"), d);
  fs::remove(d + "/governance.p7s");
  const std::string sec = " --domain 211 --security " + d;
  for (const std::string& cmd :
       {"serve --state-dir " + dir_ + "/state" + sec, "coordinator " + dir_ + "/plane.ply -o " + dir_ + "/c" + sec,
        "submit " + dir_ + "/plane.ply -o " + dir_ + "/s" + sec, "jobs" + sec, "cancel j1" + sec}) {
    const test::CliRun r = test::run_cli(cmd, dir_);
    EXPECT_EQ(r.status, 4) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find(d + "/governance.p7s: missing"), std::string::npos) << cmd << ": " << r.err;
  }
  const test::CliRun r = test::run_cli("jobs --domain 211 --security " + dir_ + "/no-such-folder", dir_);
  EXPECT_EQ(r.status, 4);
  EXPECT_NE(r.err.find("no-such-folder: not a folder"), std::string::npos) << r.err;
}

TEST_F(SecureDds, ASecureServiceJobGivesThePlainCoverWhileOutsidersSeeNothing) {
  const int d = 212;
  const std::string ref = reference();
  Process& s = start(secured({"serve", "--domain", std::to_string(d), "--state-dir", dir_ + "/state"}, cell("service")),
                     "serve");
  Process& w1 = worker(d, "w1", cell("worker-1"));
  worker(d, "w2", cell("worker-2"));
  Process& plain = worker(d, "plain", "");
  Process& foreign = worker(d, "foreign", root_ + "/other/worker-1");
  auto submit = test::start(with(secured({"submit", dir_ + "/plane.ply", "--domain", std::to_string(d), "-o",
                                          dir_ + "/out", "--job-id", "s1", "--wait", "--timeout", "120", "-q"},
                                         cell("client")),
                                 job()),
                            dir_ + "/submit.log");
  ASSERT_EQ(submit->wait(150), 0) << log("submit") << log("serve");
  EXPECT_EQ(test::slurp(dir_ + "/out/guns.csv"), ref);
  EXPECT_EQ(test::slurp(dir_ + "/state/jobs/s1/guns.csv"), ref);
  // A client of the cell lists the job; a plain one finds no service at all.
  const test::CliRun listed = test::run_cli("jobs --json --domain 212 --security " + cell("client"), dir_);
  EXPECT_EQ(listed.status, 0) << listed.err;
  EXPECT_NE(listed.out.find("\"job_id\":\"s1\""), std::string::npos) << listed.out;
  const test::CliRun outsider = test::run_cli("jobs --json --domain 212", dir_);
  EXPECT_EQ(outsider.out.find("s1"), std::string::npos) << outsider.out;
  EXPECT_NE(outsider.err.find("no service"), std::string::npos) << outsider.err;
  // The outsiders' workers were never given anything; the cell's took both patches.
  for (auto [p, name] : {std::pair{&plain, "plain"}, std::pair{&foreign, "foreign"}}) {
    const std::string l = stop(*p, name);
    EXPECT_EQ(l.find("taken"), std::string::npos) << name << ": " << l;
    EXPECT_NE(l.find("0 patches solved"), std::string::npos) << name << ": " << l;
  }
  EXPECT_NE(stop(w1, "w1").find("patches solved"), std::string::npos);
  EXPECT_NE(log("serve").find("refused participant"), std::string::npos) << log("serve");
  ::kill(s.pid, SIGTERM);
  EXPECT_EQ(s.wait(20), 0) << log("serve");
}

// The permissions are enforced where the writer would be made: a worker's identity gets no
// writer on the topics only the coordinator may write, and does get its own.
TEST_F(SecureDds, AWorkerIdentityIsDeniedTaskAndAssignmentWritersAndAClientResultWriters) {
  namespace fdds = eprosima::fastdds::dds;
  auto try_writers = [&](const std::string& folder) {
    dist::DdsOptions o;
    o.domain_id = 213;
    o.security_dir = folder;
    fdds::DomainParticipant* p =
        fdds::DomainParticipantFactory::get_instance()->create_participant(213, dist::dds_participant_qos(o));
    EXPECT_NE(p, nullptr) << folder;
    std::map<std::string, bool> made;
    if (!p) return made;
    fdds::Publisher* pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    const std::vector<std::pair<std::string, fdds::TopicDataType*>> topics{
        {"sprayplan/task", new dds::PatchTaskPubSubType()},
        {"sprayplan/assignment", new dds::AssignmentPubSubType()},
        {"sprayplan/result", new dds::PatchResultPubSubType()},
        {"sprayplan/job_request", new dds::JobRequestPubSubType()}};
    for (const auto& [name, type] : topics) {
      fdds::TypeSupport ts(type);
      ts.register_type(p);
      fdds::Topic* t = p->create_topic(name, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
      made[name] = t && pub->create_datawriter(t, fdds::DATAWRITER_QOS_DEFAULT) != nullptr;
    }
    p->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
    return made;
  };
  const auto worker = try_writers(cell("worker-1"));
  EXPECT_FALSE(worker.at("sprayplan/task"));
  EXPECT_FALSE(worker.at("sprayplan/assignment"));
  EXPECT_FALSE(worker.at("sprayplan/job_request"));
  EXPECT_TRUE(worker.at("sprayplan/result"));
  const auto client = try_writers(cell("client"));
  EXPECT_FALSE(client.at("sprayplan/result"));
  EXPECT_FALSE(client.at("sprayplan/task"));
  EXPECT_TRUE(client.at("sprayplan/job_request"));
  const auto coordinator = try_writers(cell("coordinator"));
  EXPECT_TRUE(coordinator.at("sprayplan/task"));
  EXPECT_TRUE(coordinator.at("sprayplan/assignment"));
  EXPECT_FALSE(coordinator.at("sprayplan/result"));
}

TEST_F(SecureDds, ForgedResultsOfTheRightShapeFromOutsidersNeverReachTheCover) {
  const std::string ref = reference();
  const std::string shapes = dir_ + "/shapes.json";
  // The control, plain: the forger poses as a worker, takes one assignment, reads every task and
  // answers every patch with zero times; the job ends "successfully" with its cover.
  {
    Process& f = forger("record", 214, shapes, "", "forger-plain");
    const test::CliRun r = test::run_cli(
        "coordinator " + dir_ + "/plane.ply -o " + dir_ + "/plain --domain 214 --job-id fj --min-workers 1 -q " +
            [] {
              std::string s;
              for (const std::string& a : job()) s += a + " ";
              return s;
            }(),
        dir_);
    ASSERT_EQ(r.status, 0) << r.err;
    ::kill(f.pid, SIGTERM);
    f.wait(20);
    EXPECT_NE(test::slurp(dir_ + "/plain/guns.csv"), ref);
    const double forged_max = report("plain")["stats"]["interior"]["max_abs_rel_error"];
    const double ref_max = report("reference")["stats"]["interior"]["max_abs_rel_error"];
    EXPECT_GT(forged_max, 2 * ref_max) << "the plain control's forgery did not show";
    const json fj = json::parse(log("forger-plain").substr(log("forger-plain").rfind("{\"")));
    EXPECT_EQ(fj["tasks_read"], 2);
  }
  // Secure: the same forgeries (the same job, so the same wire id and shapes) from a plain
  // participant, one of another cell, and a thief with the cell's worker-1 identity and
  // permissions of its own; and the thief again posing as a worker.
  const int d = 215;
  worker(d, "w1", cell("worker-1"));
  worker(d, "w2", cell("worker-2"));
  forger("replay", d, shapes, "", "f-plain");
  forger("replay", d, shapes, root_ + "/other/worker-2", "f-other");
  forger("replay", d, shapes, root_ + "/stolen", "f-stolen");
  Process& thief = forger("record", d, dir_ + "/stolen-shapes.json", root_ + "/stolen", "f-stolen-worker");
  std::string cmd = "coordinator " + dir_ + "/plane.ply -o " + dir_ +
                    "/secure --domain 215 --job-id fj --min-workers 2 -q "
                    "--security " +
                    cell("coordinator");
  for (const std::string& a : job()) cmd += " " + a;
  const test::CliRun r = test::run_cli(cmd, dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(test::slurp(dir_ + "/secure/guns.csv"), ref);
  EXPECT_EQ(report("secure")["distribution"]["rejected_messages"], 0);
  ::kill(thief.pid, SIGTERM);
  thief.wait(20);
  const std::string tl = log("f-stolen-worker");
  const json tj = json::parse(tl.substr(tl.rfind("{\"")));
  EXPECT_EQ(tj["assignments"], 0) << tl;
  EXPECT_EQ(tj["tasks_read"], 0) << tl;
}

/// How many of the workpiece's vertices appear, as the 24 bytes of their three little-endian
/// doubles (how CDR carries JobDescription.workpiece.vertices), in the capture.
int vertices_on_the_wire(const std::string& pcap, const Mesh& mesh) {
  const std::string wire = test::slurp(pcap);
  int found = 0;
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    double xyz[3] = {mesh.vertices(v, 0), mesh.vertices(v, 1), mesh.vertices(v, 2)};
    if (wire.find(std::string(reinterpret_cast<const char*>(xyz), sizeof xyz)) != std::string::npos) ++found;
  }
  return found;
}

TEST_F(SecureDds, OnAUdpOnlyProfileTheCaptureShowsNoPlainWorkpieceBytes) {
  ASSERT_EQ(sh("command -v tcpdump >/dev/null"), 0) << "tcpdump is missing: deploy/install-deps.sh installs it";
  const Mesh mesh = load_mesh(dir_ + "/plane.ply");
  const std::string udp = std::string(SPRAYPLAN_SOURCE_DIR) + "/deploy/profiles/localhost-udp.xml";
  auto run_captured = [&](int domain, const std::string& tag, const std::string& coordinator_folder,
                          const std::string& worker_folder) {
    const std::string pcap = dir_ + "/" + tag + ".pcap";
    procs_.push_back(test::start_program("/usr/bin/tcpdump", {"-i", "lo", "-U", "-n", "-w", pcap},
                                         dir_ + "/tcpdump-" + tag + ".log"));
    Process& dump = *procs_.back();
    std::this_thread::sleep_for(std::chrono::seconds(1));
    Process& w = worker(domain, "w-" + tag, worker_folder, {"--profile", udp});
    std::string cmd = "coordinator " + dir_ + "/plane.ply -o " + dir_ + "/" + tag + " --domain " +
                      std::to_string(domain) + " -q --profile " + udp +
                      (coordinator_folder.empty() ? "" : " --security " + coordinator_folder);
    for (const std::string& a : job()) cmd += " " + a;
    const test::CliRun r = test::run_cli(cmd, dir_);
    EXPECT_EQ(r.status, 0) << tag << ": " << r.err;
    stop(w, "w-" + tag);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    ::kill(dump.pid, SIGINT);
    dump.wait(10);
    return vertices_on_the_wire(pcap, mesh);
  };
  const int plain = run_captured(216, "plain", "", "");
  const int secure = run_captured(217, "secure", cell("coordinator"), cell("worker-1"));
  std::printf("wire: %d of %ld vertices in the clear without security, %d with it\n", plain,
              static_cast<long>(mesh.num_vertices()), secure);
  // The control: in the clear, the job's workpiece crosses the wire whole.
  EXPECT_GT(plain, mesh.num_vertices() * 9 / 10) << "of " << mesh.num_vertices();
  EXPECT_EQ(secure, 0) << "of " << mesh.num_vertices();
  EXPECT_GT(fs::file_size(dir_ + "/secure.pcap"), fs::file_size(dir_ + "/plain.pcap") / 2)
      << "the secure job was not captured";
}

}  // namespace
}  // namespace sprayplan
