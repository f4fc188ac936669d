// sprayplan-cyclone-client: a job client of `sprayplan serve` on Eclipse Cyclone DDS (issue 9,
// "another vendor"). It speaks to the Fast DDS service only through the plant-facing topics and
// the C types idlc generates from idl/sprayplan.idl, as a plant's own program would; it shares
// with sprayplan only the mesh reader (core/) and the atomic file writer.
//
//   sprayplan-cyclone-client submit WORKPIECE --domain D -o DIR [--patches P] [--options JSON]
//                                   [--job-id ID] [--timeout S] [-q]
//   sprayplan-cyclone-client jobs --domain D [--json] [--wait S]
//   sprayplan-cyclone-client cancel JOB_ID --domain D [--timeout S]
//
// `jobs` and `cancel` print what `sprayplan jobs` and `sprayplan cancel` print (the table, or
// one JSON object a line with the same keys; the job's final state).
//
// Exit status as sprayplan's (SPEC §7): 2 usage or bad request, 3 unreadable workpiece, 4 no
// service / the job failed / DDS did not start.
#include <dds/dds.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "job_listing.h"  // coordinator/: the same listing as `sprayplan jobs`
#include "sprayplan.h"    // idlc's C types
#include "sprayplan/cyclone_localhost_config.h"
#include "sprayplan/error.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/outputs.h"

namespace {

using namespace sprayplan;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

constexpr std::uint32_t kServiceProtocolVersion = 1;  // idl/dds_service.cpp's

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

const char* state_name(sprayplan_dds_ServiceState s) {
  switch (s) {
    case sprayplan_dds_SERVICE_QUEUED:
      return "QUEUED";
    case sprayplan_dds_SERVICE_RUNNING:
      return "RUNNING";
    case sprayplan_dds_SERVICE_SUCCEEDED:
      return "SUCCEEDED";
    case sprayplan_dds_SERVICE_FAILED:
      return "FAILED";
    case sprayplan_dds_SERVICE_CANCELLED:
      return "CANCELLED";
  }
  return "?";
}
/// Owns a Cyclone entity (a negative handle is the error code of its creation).
struct Entity {
  dds_entity_t h;
  explicit Entity(dds_entity_t e, const char* what) : h(e) {
    if (h < 0)
      throw environment_error(std::string("Cyclone DDS: cannot create the ") + what + ": " + dds_strretcode(h));
  }
  ~Entity() { dds_delete(h); }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
};

/// The plant-facing QoS of deploy/README.md: RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1.
dds_qos_t* service_qos() {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(5));
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  return q;
}

struct Args {
  std::string workpiece, out_dir, job_id, options = "{}";
  int domain = -1, patches = 0;
  double timeout_s = 0;
  double wait_s = 2;  // jobs: how long to listen for the service
  bool quiet = false, verbose = false, json = false;
};

void check_domain(int domain) {
  if (domain < 0 || domain > 232) throw usage_error("--domain must be in 0..232, got " + std::to_string(domain));
}

/// The client's Cyclone DDS domain (the built-in localhost-only configuration unless
/// CYCLONEDDS_URI names a plant's own) and its participant. Entities created on the
/// participant after this are deleted before it.
class Session {
 public:
  Session(int domain_id, bool verbose) {
    // Cyclone warns on stderr of every remote endpoint it cannot use: here the service's
    // protocol-internal ones, whose Fast DDS type information it rejects (deploy/README.md).
    if (!verbose) dds_set_log_mask(DDS_LC_FATAL | DDS_LC_ERROR);
    // An explicit dds_create_domain does not read CYCLONEDDS_URI itself (NULL is Cyclone's
    // defaults, with multicast on every interface): the variable's text is passed on.
    const char* uri = std::getenv("CYCLONEDDS_URI");
    const bool own_config = uri != nullptr && *uri != '\0';
    domain_ = std::make_unique<Entity>(
        dds_create_domain(static_cast<dds_domainid_t>(domain_id), own_config ? uri : kCycloneLocalhostConfig),
        "domain");
    participant_ = std::make_unique<Entity>(
        dds_create_participant(static_cast<dds_domainid_t>(domain_id), nullptr, nullptr), "participant");
  }
  dds_entity_t participant() const { return participant_->h; }

  /// A topic of the service's types by its name (e.g. "sprayplan/job_progress").
  Entity topic(const dds_topic_descriptor_t* type, const std::string& name) const {
    return Entity(dds_create_topic(participant(), type, name.c_str(), nullptr, nullptr), ("topic " + name).c_str());
  }
  /// A reader or writer of `t` with the plant-facing QoS (service_qos).
  Entity reader(const Entity& t, const std::string& name) const { return endpoint(false, t, name); }
  Entity writer(const Entity& t, const std::string& name) const { return endpoint(true, t, name); }

 private:
  Entity endpoint(bool write, const Entity& t, const std::string& name) const {
    dds_qos_t* q = service_qos();
    const dds_entity_t e =
        write ? dds_create_writer(participant(), t.h, q, nullptr) : dds_create_reader(participant(), t.h, q, nullptr);
    dds_delete_qos(q);
    return Entity(e, ((write ? "writer of " : "reader of ") + name).c_str());
  }

  std::unique_ptr<Entity> domain_, participant_;  // declared in creation order: deleted in reverse
};

/// One job's state from sprayplan/job_progress.
struct Progress {
  sprayplan_dds_ServiceState state = sprayplan_dds_SERVICE_QUEUED;
  std::string phase, message;
  std::uint32_t patches_done = 0, patches_total = 0;
  double objective = 0, eta_s = -1;
  std::int32_t queue_position = -1;
};

bool is_final(sprayplan_dds_ServiceState s) {
  return s == sprayplan_dds_SERVICE_SUCCEEDED || s == sprayplan_dds_SERVICE_FAILED ||
         s == sprayplan_dds_SERVICE_CANCELLED;
}

/// Takes every progress sample the reader holds into `jobs`: the latest state of each job.
void take_progress(dds_entity_t reader, std::map<std::string, Progress>& jobs) {
  constexpr int kBatch = 16;
  void* samples[kBatch];
  dds_sample_info_t infos[kBatch];
  while (true) {
    samples[0] = nullptr;
    const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
    if (n <= 0) return;
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* p = static_cast<const sprayplan_dds_JobProgress*>(samples[i]);
      if (p->protocol_version != kServiceProtocolVersion) continue;
      Progress& j = jobs[p->job_id];
      j.state = p->state;
      j.phase = p->phase;
      j.message = p->message;
      j.patches_done = p->patches_done;
      j.patches_total = p->patches_total;
      j.objective = p->objective;
      j.eta_s = p->eta_s;
      j.queue_position = p->queue_position;
    }
    dds_return_loan(reader, samples, n);
  }
}

std::string default_job_id(const std::string& workpiece) {
  std::string clean;
  for (char c : fs::path(workpiece).stem().string())
    clean += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  if (clean.empty()) clean = "job";
  return "cyclone-" + clean.substr(0, 100) + "-" +
         std::to_string(std::chrono::system_clock::now().time_since_epoch() / std::chrono::milliseconds(1)) + "-" +
         std::to_string(getpid());
}

int submit(const Args& a) {
  check_domain(a.domain);
  if (!(a.timeout_s >= 0)) throw usage_error("--timeout must be >= 0");
  nlohmann::json options;
  try {
    options = nlohmann::json::parse(a.options);
  } catch (const nlohmann::json::exception& e) {
    throw usage_error(std::string("--options is not JSON: ") + e.what());
  }
  if (!options.is_object()) throw usage_error("--options must be one JSON object of plan options");
  if (a.patches > 0) options["patches"] = a.patches;
  const std::string options_json = options.dump();
  const std::string job_id = a.job_id.empty() ? default_job_id(a.workpiece) : a.job_id;

  // The workpiece as `sprayplan submit` sends it: loaded in mm, not flipped, no mask.
  MeshLoadOptions lo;
  lo.flip = false;
  Mesh mesh = load_mesh(a.workpiece, lo);
  if (mesh.has_mask()) throw usage_error("masks are not supported by the job service yet");
  std::vector<double> vertices(mesh.vertices.data(), mesh.vertices.data() + mesh.vertices.size());
  std::vector<std::int32_t> faces(static_cast<size_t>(mesh.faces.size()));
  for (Eigen::Index i = 0; i < mesh.faces.rows(); ++i)
    for (int k = 0; k < 3; ++k) faces[static_cast<size_t>(3 * i + k)] = static_cast<std::int32_t>(mesh.faces(i, k));
  std::vector<double> target(mesh.vertex_target_mm.data(), mesh.vertex_target_mm.data() + mesh.vertex_target_mm.size());

  Session dds(a.domain, a.verbose);
  const Entity request_t = dds.topic(&sprayplan_dds_JobRequest_desc, "sprayplan/job_request");
  const Entity progress_t = dds.topic(&sprayplan_dds_JobProgress_desc, "sprayplan/job_progress");
  const Entity result_t = dds.topic(&sprayplan_dds_JobResult_desc, "sprayplan/job_result");
  const Entity progress_r = dds.reader(progress_t, "sprayplan/job_progress");
  const Entity result_r = dds.reader(result_t, "sprayplan/job_result");
  const Entity request_w = dds.writer(request_t, "sprayplan/job_request");

  sprayplan_dds_JobRequest r{};
  r.job_id = const_cast<char*>(job_id.c_str());
  r.protocol_version = kServiceProtocolVersion;
  r.workpiece.vertices = {static_cast<uint32_t>(vertices.size()), static_cast<uint32_t>(vertices.size()),
                          vertices.data(), false};
  r.workpiece.faces = {static_cast<uint32_t>(faces.size()), static_cast<uint32_t>(faces.size()), faces.data(), false};
  r.workpiece.vertex_target_mm = {static_cast<uint32_t>(target.size()), static_cast<uint32_t>(target.size()),
                                  target.data(), false};
  r.options_json = const_cast<char*>(options_json.c_str());
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  std::string client = std::string("sprayplan-cyclone-client on ") + host + ":" + std::to_string(getpid());
  r.client = client.data();
  // TRANSIENT_LOCAL: the service gets the request when it matches, now or later.
  if (const dds_return_t rc = dds_write(request_w.h, &r); rc != DDS_RETCODE_OK)
    throw environment_error(std::string("Cyclone DDS: cannot write the request: ") + dds_strretcode(rc));
  if (!a.quiet)
    std::fprintf(stderr, "sprayplan-cyclone-client: sent job %s (%s)\n", job_id.c_str(), options_json.c_str());

  const bool tty = !a.quiet && isatty(STDERR_FILENO);
  const double limit = a.timeout_s > 0 ? a.timeout_s : 0;
  const auto t0 = Clock::now();
  std::string last_line;
  bool warned_silent = false;
  constexpr int kBatch = 16;
  void* samples[kBatch];
  dds_sample_info_t infos[kBatch];
  while (limit == 0 || since(t0) < limit) {
    // Progress: the service's state of every job it knows; ours is the one with our id.
    samples[0] = nullptr;
    const dds_return_t n = dds_take(progress_r.h, samples, infos, kBatch, kBatch);
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* p = static_cast<const sprayplan_dds_JobProgress*>(samples[i]);
      if (job_id != p->job_id) continue;
      char line[512];
      std::snprintf(line, sizeof line, "job %s: %s %s, patches %u/%u%s%s", p->job_id, state_name(p->state), p->phase,
                    p->patches_done, p->patches_total,
                    p->eta_s >= 0 ? (", about " + std::to_string(std::lround(p->eta_s)) + " s left").c_str() : "",
                    *p->message ? (std::string(": ") + p->message).c_str() : "");
      if (!a.quiet && line != last_line) {
        if (tty)
          std::fprintf(stderr, "\r\033[K%s", line);
        else
          std::fprintf(stderr, "%s\n", line);
        last_line = line;
      }
    }
    if (n > 0) dds_return_loan(progress_r.h, samples, n);

    // The result follows the final progress; it is durable, so a late reader still gets it.
    samples[0] = nullptr;
    const dds_return_t m = dds_take(result_r.h, samples, infos, kBatch, kBatch);
    std::optional<int> status;
    for (dds_return_t i = 0; i < m && !status; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* res = static_cast<const sprayplan_dds_JobResult*>(samples[i]);
      if (job_id != res->job_id || res->protocol_version != kServiceProtocolVersion) continue;
      if (tty) std::fprintf(stderr, "\n");
      if (res->state != sprayplan_dds_SERVICE_SUCCEEDED) {
        std::fprintf(stderr, "sprayplan-cyclone-client: error: job %s %s: %s\n", job_id.c_str(), state_name(res->state),
                     res->message);
        status = std::string(res->message).rfind("bad request", 0) == 0 ? 2 : 4;
        break;
      }
      try {
        write_result_texts(a.out_dir, res->guns_csv, res->report_json);
      } catch (...) {
        dds_return_loan(result_r.h, samples, m);  // the loan goes back whatever the disk says
        throw;
      }
      std::printf(
          "sprayplan-cyclone-client: wrote %s/{guns.csv,report.json}: job %s, %u guns, %u samples; reachable "
          "interior mean %.3f %%, max %.3f %%; %.2f s\n",
          a.out_dir.c_str(), job_id.c_str(), res->guns, res->samples, 100 * res->interior_mean_abs_rel_error,
          100 * res->interior_max_abs_rel_error, res->seconds);
      status = 0;
    }
    if (m > 0) dds_return_loan(result_r.h, samples, m);
    if (status) return *status;

    // Matched endpoints that carry no data are the symptom of types that disagree (e.g. their
    // extensibility, deploy/README.md): say so rather than wait in silence.
    if (!warned_silent && last_line.empty() && since(t0) > 10) {
      dds_publication_matched_status_t pm{};
      dds_get_publication_matched_status(request_w.h, &pm);
      if (pm.current_count > 0 && !a.quiet)
        std::fprintf(stderr,
                     "sprayplan-cyclone-client: warning: the service's reader matched but no progress came in "
                     "10 s: do both sides' types come from the same idl/sprayplan.idl?\n");
      warned_silent = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  throw environment_error("no result from a service on domain " + std::to_string(a.domain) + " within " +
                          std::to_string(static_cast<int>(limit)) + " s (job " + job_id + ")");
}

/// `sprayplan jobs`: every job the service knows, from its durable progress states.
int jobs(const Args& a) {
  check_domain(a.domain);
  if (!(a.wait_s >= 0)) throw usage_error("--wait must be >= 0");
  Session dds(a.domain, a.verbose);
  const Entity progress_t = dds.topic(&sprayplan_dds_JobProgress_desc, "sprayplan/job_progress");
  const Entity progress_r = dds.reader(progress_t, "sprayplan/job_progress");
  auto service_present = [&] {
    dds_subscription_matched_status_t m{};
    dds_get_subscription_matched_status(progress_r.h, &m);
    return m.current_count > 0;
  };
  const auto t0 = Clock::now();
  while (!service_present() && since(t0) < a.wait_s) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (!service_present())
    throw environment_error("no service on domain " + std::to_string(a.domain) + " within " + std::to_string(a.wait_s) +
                            " s");
  // The durable states follow the match, but Cyclone cannot say when they are all in
  // (dds_reader_wait_for_historical_data returns at once for TRANSIENT_LOCAL), and they may come
  // a writer's heartbeat after it (deploy/README.md). So: until none came for 0.5 s, at least
  // 0.5 s, and up to 4 s while none came (a service with no jobs has none to send).
  std::map<std::string, Progress> all;
  const auto matched = Clock::now();
  auto last = matched;
  while (true) {
    const size_t before = all.size();
    take_progress(progress_r.h, all);
    if (all.size() != before) last = Clock::now();
    const double quiet = since(last);
    if (since(matched) >= 0.5 && ((!all.empty() && quiet >= 0.5) || since(matched) >= 4)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (a.verbose)
    std::fprintf(stderr, "sprayplan-cyclone-client: %zu job states, the last %.2f s after the match\n", all.size(),
                 std::chrono::duration<double>(last - matched).count());
  cli::print_job_header(a.json);
  for (const auto& [id, p] : all)
    cli::print_job({id, state_name(p.state), p.phase, p.patches_done, p.patches_total, p.objective, p.eta_s,
                    p.queue_position, p.message},
                   a.json);
  return 0;
}

/// `sprayplan cancel`: asks the service to cancel a job and waits for the job's final state.
int cancel(const Args& a) {
  check_domain(a.domain);
  if (!(a.timeout_s > 0)) throw usage_error("--timeout must be > 0");
  Session dds(a.domain, a.verbose);
  const Entity cancel_t = dds.topic(&sprayplan_dds_JobCancel_desc, "sprayplan/job_cancel");
  const Entity progress_t = dds.topic(&sprayplan_dds_JobProgress_desc, "sprayplan/job_progress");
  const Entity progress_r = dds.reader(progress_t, "sprayplan/job_progress");
  const Entity cancel_w = dds.writer(cancel_t, "sprayplan/job_cancel");
  sprayplan_dds_JobCancel c{};
  c.job_id = const_cast<char*>(a.job_id.c_str());
  c.protocol_version = kServiceProtocolVersion;
  // TRANSIENT_LOCAL: the service gets the cancel when it matches.
  if (const dds_return_t rc = dds_write(cancel_w.h, &c); rc != DDS_RETCODE_OK)
    throw environment_error(std::string("Cyclone DDS: cannot write the cancel: ") + dds_strretcode(rc));
  const auto t0 = Clock::now();
  std::map<std::string, Progress> all;
  while (since(t0) < a.timeout_s) {
    take_progress(progress_r.h, all);
    auto it = all.find(a.job_id);
    if (it != all.end() && is_final(it->second.state)) {
      std::printf("sprayplan-cyclone-client: job %s: %s%s%s\n", a.job_id.c_str(), state_name(it->second.state),
                  it->second.message.empty() ? "" : ": ", it->second.message.c_str());
      return 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  throw environment_error("the service did not confirm the cancel of job " + a.job_id + " within " +
                          std::to_string(static_cast<int>(a.timeout_s)) + " s");
}

int run(int argc, char** argv) {
  CLI::App app{"sprayplan-cyclone-client: a job client of `sprayplan serve` over Eclipse Cyclone DDS"};
  app.require_subcommand(1);
  Args a;
  CLI::App* s =
      app.add_subcommand("submit", "send a job, follow it and write guns.csv and report.json from its result");
  s->add_option("workpiece", a.workpiece, "mesh file (mm)")->required();
  s->add_option("--domain", a.domain, "DDS domain of the service (0..232)")->required();
  s->add_option("-o,--output", a.out_dir, "output folder")->required();
  s->add_option("--patches", a.patches, "patches to cut the workpiece into (default: the service's)");
  s->add_option("--options", a.options,
                "further plan options as one JSON object, keys the long option names (--config's schema)");
  s->add_option("--job-id", a.job_id, "job id (default: from the file name, the time and the process id)");
  s->add_option("--timeout", a.timeout_s, "give up after this many seconds (0: never)")->capture_default_str();
  s->add_flag("-q,--quiet", a.quiet, "print nothing but errors and the summary");
  s->add_flag("-v,--verbose", a.verbose, "show Cyclone DDS's warnings (discovery)");
  CLI::App* j = app.add_subcommand("jobs", "list the jobs of a service and their states (as `sprayplan jobs`)");
  j->add_option("--domain", a.domain, "DDS domain of the service (0..232)")->required();
  j->add_flag("--json", a.json, "one JSON object a line");
  j->add_option("--wait", a.wait_s, "seconds to listen for the service")->capture_default_str();
  j->add_flag("-v,--verbose", a.verbose, "show Cyclone DDS's warnings (discovery)");
  CLI::App* c = app.add_subcommand("cancel", "cancel a queued or running job of a service (as `sprayplan cancel`)");
  c->add_option("job_id", a.job_id, "the job")->required();
  c->add_option("--domain", a.domain, "DDS domain of the service (0..232)")->required();
  c->add_option("--timeout", a.timeout_s, "seconds to wait for the service's answer (default 5)");
  c->add_flag("-v,--verbose", a.verbose, "show Cyclone DDS's warnings (discovery)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (j->parsed()) return jobs(a);
    if (c->parsed()) {
      Args ca = a;
      if (c->count("--timeout") == 0) ca.timeout_s = 5;  // submit's default (0) means never
      return cancel(ca);
    }
    return submit(a);
  } catch (const Error& e) {
    std::fprintf(stderr, "sprayplan-cyclone-client: error: %s\n", e.what());
    return e.exit_status();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sprayplan-cyclone-client: error: %s\n", e.what());
    return 4;
  }
}

}  // namespace

int main(int argc, char** argv) {
  // Only setting up the command line can throw here (run() catches the rest).
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sprayplan-cyclone-client: error: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "sprayplan-cyclone-client: error: unknown exception\n");
  }
  return 4;
}
