#include "serve_command.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "dds_service.h"
#include "dds_transport.h"
#include "job_journal.h"
#include "job_listing.h"
#include "json_config.h"
#include "progress.h"
#include "sprayplan/dist/coordinator.h"
#include "sprayplan/error.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/outputs.h"
#include "sprayplan/stopwatch.h"

namespace sprayplan::cli {

namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using dist::JobProgress;
using dist::JobRequest;
using dist::JobResult;
using dist::ServiceState;

std::atomic<bool> g_stop{false};
extern "C" void stop_service(int) { g_stop = true; }

// Options a request may not carry: they name files on the client's machine, or concern the
// client's process (threads, terminal), or were applied by the client (units: the mesh arrives
// in mm).
const std::set<std::string>& refused_keys() {
  static const std::set<std::string> k{"profile-csv", "efficiency-csv", "calibration", "mask",
                                       "keep-out",    "config",         "threads",     "quiet",
                                       "units",       "unit-scale",     "workers"};
  return k;
}

void add_dds(CLI::App& c, int& domain, std::string& profile, std::string& security) {
  c.add_option("--domain", domain, "DDS domain id (0-232)")->required();
  c.add_option("--profile", profile, "Fast DDS XML profile file (default: the built-in localhost-only profile)");
  c.add_option("--security", security,
               "DDS-Security: this participant's folder from deploy/security/make-pki.sh (identity, CAs, governance, "
               "permissions); default: none");
}

dist::DdsOptions dds_options(int domain, const std::string& profile, const std::string& security,
                             const std::string& name) {
  dist::DdsOptions o;
  o.domain_id = domain;
  o.profile_file = profile;
  o.security_dir = security;
  o.participant_name = name;
  std::string why;
  if (!o.validate(&why)) throw usage_error(why);
  return o;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The plan options of a request, through the same option table and --config reader as the
/// command line: one schema.
struct ParsedRequest {
  PlanArguments args;
};

ParsedRequest parse_request(const JobRequest& r) {
  ParsedRequest p;
  nlohmann::ordered_json j;
  try {
    j = nlohmann::ordered_json::parse(r.options_json.empty() ? std::string("{}") : r.options_json);
  } catch (const json::exception&) {
    throw usage_error("options_json is not valid JSON");
  }
  if (!j.is_object()) throw usage_error("options_json must be one JSON object of option names and values");
  CLI::App app{"job request", "request"};
  add_model_options(app, p.args);
  add_solver_options(app, p.args);
  add_distribution_options(app, p.args, false);
  for (auto it = j.begin(); it != j.end(); ++it) {
    const auto refuse = [&] {
      return usage_error("option '" + it.key() +
                         "' is not accepted in a job request (it names a file or concerns the client)");
    };
    if (refused_keys().count(it.key())) throw refuse();
    // report.json's spelling too (a plant repeats a job from its report): the option it gives.
    const auto given = option_given(app, it.key(), it.value(), j, "options_json key '" + it.key() + "'");
    // (a report's unit_scale of 1 says what a request's mesh is anyway: in mm)
    if (given && given->first == "unit-scale" && it.value().is_number() && it.value().get<double>() == 1.0) continue;
    if (given && refused_keys().count(given->first)) throw refuse();
  }
  std::vector<std::string> none;
  app.parse(none);
  apply_json_options(app, r.options_json.empty() ? std::string("{}") : r.options_json, "options_json");
  finalise(p.args);
  if (p.args.plan.solver == SolverKind::kNone)
    throw usage_error("a service job needs a solver (lbfgsb, gauss-newton or descent), not none");
  if (r.workpiece.has_mask()) throw usage_error("masks are not supported in distributed runs yet");
  return p;
}

class Service {
 public:
  explicit Service(const ServeArguments& a)
      : a_(a),
        journal_(a.state_dir),
        endpoint_(dds_options(a.domain, a.profile, a.security, "sprayplan serve"),
                  dist::ServiceEndpoint::Role::kService, a.keep_results) {
    dist::DdsOptions t = dds_options(a.domain, a.profile, a.security, "sprayplan serve coordinator");
    t.lease_s = a.lease_s;
    t.max_worker_lease_s = a.max_worker_lease_s;
    std::string why;
    if (!t.validate(&why)) throw usage_error(why);
    transport_ = dist::make_dds_coordinator_transport(t);
    if (!a.quiet)
      for (const std::string& e : endpoint_.overridden_qos())
        std::fprintf(stderr, "sprayplan: QoS of %s from the profile %s\n", e.c_str(), a.profile.c_str());
    restore();
  }

  int run() {
    if (!a_.quiet)
      std::fprintf(stderr, "sprayplan: serving jobs on domain %d, state in %s (%zu queued)\n", a_.domain,
                   a_.state_dir.c_str(), queue_.size());
    while (!g_stop) {
      pump();
      if (queue_.empty()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        continue;
      }
      Queued q = std::move(queue_.front());
      queue_.pop_front();
      publish_positions();
      run_job(q);
    }
    if (!a_.quiet) std::fprintf(stderr, "sprayplan: service stops (%zu jobs stay queued)\n", queue_.size());
    return 0;
  }

 private:
  struct Queued {
    JobRequest request;
    std::int64_t seq = 0;
  };

  void publish(const JobProgress& p) {
    known_[p.job_id] = p;
    endpoint_.publish_progress(p);
  }

  void publish_positions() {
    for (size_t i = 0; i < queue_.size(); ++i) {
      JobProgress p;
      p.job_id = queue_[i].request.job_id;
      p.state = ServiceState::kQueued;
      p.phase = "queued";
      p.queue_position = static_cast<int>(i);
      publish(p);
    }
  }

  /// A final state for a job: progress, result and (when it was accepted) the journal.
  void finish(const std::string& id, ServiceState s, const std::string& message, bool journaled, JobResult r = {}) {
    if (journaled) journal_.set_state(id, s, message);
    JobProgress p = known_[id];
    p.job_id = id;
    p.state = s;
    p.phase = s == ServiceState::kSucceeded ? "done" : service_state_name(s);
    p.queue_position = -1;
    p.eta_s = 0;
    p.message = message;
    if (s == ServiceState::kSucceeded) p.patches_done = p.patches_total;
    publish(p);
    r.job_id = id;
    r.state = s;
    r.message = message;
    endpoint_.publish_result(r);
    if (!a_.quiet)
      std::fprintf(stderr, "sprayplan: job %s %s%s%s\n", id.c_str(), service_state_name(s), message.empty() ? "" : ": ",
                   message.c_str());
  }

  /// The result of a finished job, from its folder (outputs and journal).
  JobResult stored_result(const std::string& id) {
    JobResult r;
    const std::string dir = journal_.job_dir(id);
    r.guns_csv = slurp(dir + "/guns.csv");
    r.report_json = slurp(dir + "/report.json");
    try {
      const json rep = json::parse(r.report_json);
      r.guns = rep.at("counts").at("guns").get<long>();
      r.samples = rep.at("counts").at("samples").get<long>();
      r.interior_mean_abs_rel_error = rep.at("stats").at("interior").at("mean_abs_rel_error").get<double>();
      r.interior_max_abs_rel_error = rep.at("stats").at("interior").at("max_abs_rel_error").get<double>();
      r.seconds = rep.at("timings_s").at("total").get<double>();
    } catch (const std::exception&) {
    }
    return r;
  }

  void restore() {
    std::vector<dist::JournalEntry> entries = journal_.load();
    std::deque<std::string> finals;
    for (dist::JournalEntry& e : entries) {
      next_seq_ = std::max(next_seq_, e.seq + 1);
      JobProgress p;
      p.job_id = e.request.job_id;
      p.state = e.state;
      p.message = e.message;
      if (dist::is_final(e.state)) {
        p.phase = e.state == ServiceState::kSucceeded ? "done" : service_state_name(e.state);
        known_[p.job_id] = p;
        finals.push_back(p.job_id);
      } else {
        queue_.push_back({std::move(e.request), e.seq});  // RUNNING ones resume first: their seq is lower
      }
    }
    // The last K finished jobs' results are durable again for late readers.
    while (static_cast<int>(finals.size()) > a_.keep_results) finals.pop_front();
    for (const std::string& id : finals) {
      endpoint_.publish_progress(known_[id]);
      JobResult r = known_[id].state == ServiceState::kSucceeded ? stored_result(id) : JobResult{};
      r.job_id = id;
      r.state = known_[id].state;
      r.message = known_[id].message;
      endpoint_.publish_result(r);
    }
    publish_positions();
  }

  void pump() {
    std::vector<dist::BadRequest> bad;
    std::vector<JobRequest> requests = endpoint_.take_requests(&bad);
    for (const dist::BadRequest& b : bad)
      if (!known_.count(b.job_id)) finish(b.job_id, ServiceState::kFailed, "bad request: " + b.why, false);
    for (JobRequest& r : requests) on_request(std::move(r));
    for (const std::string& id : endpoint_.take_cancels()) on_cancel(id);
  }

  void on_request(JobRequest r) {
    const std::string id = r.job_id;
    if (known_.count(id)) {
      // The same id again is the same job: never run twice. Its state goes out again (a client
      // that restarted reads it from there).
      endpoint_.publish_progress(known_[id]);
      if (dist::is_final(known_[id].state)) {
        JobResult res = known_[id].state == ServiceState::kSucceeded ? stored_result(id) : JobResult{};
        res.job_id = id;
        res.state = known_[id].state;
        res.message = known_[id].message;
        endpoint_.publish_result(res);
      }
      return;
    }
    std::string why;
    if (!dist::valid_service_job_id(id, &why)) return finish(id, ServiceState::kFailed, "bad request: " + why, false);
    try {
      parse_request(r);
    } catch (const Error& e) {
      return finish(id, ServiceState::kFailed, std::string("bad request: ") + e.what(), false);
    }
    if (static_cast<int>(queue_.size()) >= a_.max_queued)
      return finish(id, ServiceState::kFailed,
                    "refused: the queue is full (" + std::to_string(queue_.size()) + " jobs queued, --max-queued " +
                        std::to_string(a_.max_queued) + ")",
                    false);
    journal_.accept(r, next_seq_);
    queue_.push_back({std::move(r), next_seq_++});
    publish_positions();
  }

  void on_cancel(const std::string& id) {
    for (auto it = queue_.begin(); it != queue_.end(); ++it)
      if (it->request.job_id == id) {
        queue_.erase(it);
        finish(id, ServiceState::kCancelled, "cancelled while queued", true);
        publish_positions();
        return;
      }
    if (id == running_) cancel_running_ = true;
  }

  void run_job(Queued& q) {
    const std::string id = q.request.job_id;
    running_ = id;
    cancel_running_ = false;
    const auto t0 = Clock::now();
    ParsedRequest parsed;
    try {
      parsed = parse_request(q.request);
    } catch (const Error& e) {
      finish(id, ServiceState::kFailed, std::string("bad request: ") + e.what(), true);
      running_.clear();
      return;
    }
    journal_.set_state(id, ServiceState::kRunning, "");
    dist::CoordinatorOptions co;
    co.min_workers = a_.min_workers;
    co.worker_wait_s = a_.worker_wait_s;
    co.patch_timeout_s = a_.patch_timeout_s;
    co.ack_timeout_s = a_.ack_timeout_s;
    co.job_id = id;
    co.transport_name = "fast-dds";
    co.reuse = journal_.patches(id);
    // The service's own work on top of the coordinator's: journal writes and the result message.
    double own_s = 0;
    co.on_patch_done = [&](const dist::PatchResult& r) {
      const auto tj = Clock::now();
      journal_.add_patch(id, r);
      own_s += seconds_since(tj);
    };
    co.cancelled = [&] {
      pump();
      return cancel_running_ || g_stop.load();
    };
    JobProgress p;
    p.job_id = id;
    p.state = ServiceState::kRunning;
    p.phase = "setup";
    p.patches_total = parsed.args.plan.distribution.patch_count();
    p.patches_done = static_cast<int>(co.reuse.size());
    publish(p);
    auto last = Clock::now();
    auto patches_start = Clock::now();
    int done_at_start = -1;
    const ProgressFn progress = [&](const ProgressEvent& e) {
      const bool phase_changed = e.phase != p.phase;
      if (e.phase == "patches") {
        if (done_at_start < 0) done_at_start = e.iteration, patches_start = Clock::now();
        if (e.iteration > 0) p.patches_done = e.iteration;
        p.objective = e.objective;
        const int solved = p.patches_done - done_at_start;
        p.eta_s = solved > 0 ? seconds_since(patches_start) / solved * (p.patches_total - p.patches_done) : -1;
      } else {
        p.eta_s = -1;
        if (e.objective != 0) p.objective = e.objective;
      }
      p.phase = e.phase;
      if (phase_changed || seconds_since(last) > 0.25) {
        last = Clock::now();
        publish(p);
        pump();
      }
      // A cancel stops the job within the next progress event (solver iterations are short).
      if (cancel_running_ || g_stop) throw dist::JobCancelled();
    };
    PlanResult result;
    try {
      result = dist::Coordinator(*transport_, co).run(q.request.workpiece, parsed.args.plan, progress);
    } catch (const dist::JobCancelled&) {
      running_.clear();
      if (cancel_running_) {
        finish(id, ServiceState::kCancelled, "cancelled while running", true);
      } else {
        // SIGTERM: the job stays RUNNING in the journal and resumes at the next start.
        queue_.push_front(std::move(q));
      }
      return;
    } catch (const Error& e) {
      running_.clear();
      finish(id, ServiceState::kFailed, e.what(), true);
      return;
    }
    running_.clear();
    RunInfo info;
    info.command = "serve";
    info.workpiece = "job request " + id;
    const std::string dir = journal_.job_dir(id);
    try {
      write_outputs(dir, result, info);
    } catch (const Error& e) {
      finish(id, ServiceState::kFailed, e.what(), true);
      return;
    }
    const auto tr = Clock::now();
    JobResult r = stored_result(id);
    r.seconds = seconds_since(t0);
    finish(id, ServiceState::kSucceeded, "outputs in " + dir, true, r);
    own_s += seconds_since(tr);
    if (!a_.quiet)
      std::fprintf(stderr, "sprayplan: job %s took %.2f s, %.3f s of it the service's own (journal, result message)\n",
                   id.c_str(), seconds_since(t0), own_s);
  }

  const ServeArguments& a_;
  dist::JobJournal journal_;
  dist::ServiceEndpoint endpoint_;
  std::unique_ptr<dist::CoordinatorTransport> transport_;
  std::deque<Queued> queue_;
  std::map<std::string, JobProgress> known_;
  std::int64_t next_seq_ = 1;
  std::string running_;
  bool cancel_running_ = false;
};

std::string default_job_id(const std::string& workpiece) {
  std::string stem = fs::path(workpiece).stem().string();
  std::string clean;
  for (char c : stem) clean += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  if (clean.empty() || clean[0] == '.') clean = "job" + clean;
  return clean.substr(0, 120) + "-" +
         std::to_string(std::chrono::system_clock::now().time_since_epoch() / std::chrono::milliseconds(1)) + "-" +
         std::to_string(getpid());
}

/// The options given on the submit command line, as a request's options_json.
std::string given_options(CLI::App& command) {
  static const std::set<std::string> own{"domain", "profile", "security", "output",
                                         "wait",   "timeout", "job-id",   "help"};
  json j = json::object();
  for (const CLI::Option* opt : command.get_options()) {
    if (opt->count() == 0 || opt->get_lnames().empty()) continue;
    const std::string key = opt->get_lnames().front();
    if (own.count(key) || key == "quiet" || key == "threads" || key == "units" || key == "unit-scale") continue;
    if (refused_keys().count(key))
      throw usage_error("--" + key + " names a file on this machine: a job request carries no files");
    const std::vector<std::string>& res = opt->results();
    if (res.size() == 1)
      j[key] = res.front();
    else
      j[key] = res;
  }
  return j.dump();
}

}  // namespace

ServiceCommands add_service_commands(CLI::App& app, ServeArguments& s, SubmitArguments& u, JobsArguments& j,
                                     CancelArguments& c) {
  ServiceCommands out;
  CLI::App* serve = app.add_subcommand("serve", "a long-running job service over DDS (SIGTERM stops it cleanly)");
  add_dds(*serve, s.domain, s.profile, s.security);
  serve->add_option("--state-dir", s.state_dir, "journal and outputs (DIR/jobs/<job id>/)")->required();
  serve->add_option("--max-queued", s.max_queued, "refuse a job when this many are queued")->capture_default_str();
  serve->add_option("--keep-results", s.keep_results, "results kept durable for late readers")->capture_default_str();
  serve->add_option("--min-workers", s.min_workers, "wait for this many workers before a job's first assignment")
      ->capture_default_str();
  serve->add_option("--worker-wait", s.worker_wait_s, "fail a job when no usable worker came for this many seconds")
      ->capture_default_str();
  serve->add_option("--patch-timeout", s.patch_timeout_s, "reassign a patch solved longer than this (0: never)")
      ->capture_default_str();
  serve->add_option("--ack-timeout", s.ack_timeout_s, "reassign an assignment not taken up within this many seconds")
      ->capture_default_str();
  serve->add_option("--lease", s.lease_s, "the service's own liveliness lease (s)")->capture_default_str();
  serve->add_option("--max-worker-lease", s.max_worker_lease_s, "ignore workers whose lease is longer (s)")
      ->capture_default_str();
  serve->add_flag("-q,--quiet", s.quiet, "print nothing but errors");
  out.serve = serve;

  CLI::App* submit =
      app.add_subcommand("submit", "send a job to `sprayplan serve` and (with --wait) write its outputs");
  submit->add_option("workpiece", u.workpiece, "mesh file")->required();
  submit->add_option("-o,--output", u.out_dir, "output folder (guns.csv and report.json)")->required();
  add_dds(*submit, u.domain, u.profile, u.security);
  add_model_options(*submit, u.plan);
  add_solver_options(*submit, u.plan);
  add_distribution_options(*submit, u.plan, false);
  submit->add_option("--job-id", u.job_id, "job id (default: from the file name, the time and the process id)");
  submit->add_flag("--wait", u.wait, "follow the job and write its outputs when it is done");
  submit->add_option("--timeout", u.timeout_s, "give up after this many seconds (0: never with --wait, 30 without)")
      ->capture_default_str();
  out.submit = submit;

  CLI::App* jobs = app.add_subcommand("jobs", "list the jobs of a service and their states");
  add_dds(*jobs, j.domain, j.profile, j.security);
  jobs->add_flag("--json", j.json, "one JSON object a line");
  jobs->add_option("--wait", j.wait_s, "seconds to listen for the service")->capture_default_str();
  out.jobs = jobs;

  CLI::App* cancel = app.add_subcommand("cancel", "cancel a queued or running job of a service");
  cancel->add_option("job_id", c.job_id, "the job")->required();
  add_dds(*cancel, c.domain, c.profile, c.security);
  cancel->add_option("--timeout", c.timeout_s, "seconds to wait for the service's answer")->capture_default_str();
  out.cancel = cancel;
  return out;
}

int run_serve(const ServeArguments& a) {
  if (a.max_queued < 1) throw usage_error("--max-queued must be >= 1, got " + std::to_string(a.max_queued));
  if (a.keep_results < 1) throw usage_error("--keep-results must be >= 1, got " + std::to_string(a.keep_results));
  g_stop = false;
  std::signal(SIGINT, stop_service);
  std::signal(SIGTERM, stop_service);
  Service service(a);
  return service.run();
}

int run_submit(SubmitArguments& a, CLI::App& command) {
  finalise(a.plan);
  if (!(a.timeout_s >= 0)) throw usage_error("--timeout must be >= 0");
  const std::string options = given_options(command);
  JobRequest r;
  r.job_id = a.job_id.empty() ? default_job_id(a.workpiece) : a.job_id;
  std::string why;
  if (!dist::valid_service_job_id(r.job_id, &why)) throw usage_error("--job-id: " + why);
  MeshLoadOptions lo;
  lo.unit_scale = a.plan.plan.unit_scale;
  lo.flip = false;
  MeshLoadReport report;
  r.workpiece = load_mesh(a.workpiece, lo, &report);
  // A request carries no mask (distributed runs do not support masks yet): refuse rather than
  // plan the masked surface as if it were to be coated.
  if (r.workpiece.has_mask())
    throw usage_error(
        "masks (a PLY 'mask' property) are not supported in distributed runs yet: plan without the service");
  if (!a.plan.quiet)
    for (const std::string& w : report.warnings) std::fprintf(stderr, "sprayplan: warning: %s\n", w.c_str());
  r.options_json = options;
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  r.client = std::string("sprayplan submit on ") + host + ":" + std::to_string(getpid());
  dist::ServiceEndpoint ep(dds_options(a.domain, a.profile, a.security, "sprayplan submit"),
                           dist::ServiceEndpoint::Role::kClient);
  ep.publish_request(r);
  const double limit = a.timeout_s > 0 ? a.timeout_s : a.wait ? 0 : 30;
  const auto t0 = Clock::now();
  const bool tty = !a.plan.quiet && stderr_is_terminal();
  std::string last_line;
  while (limit == 0 || seconds_since(t0) < limit) {
    const auto& all = ep.progress();
    auto it = all.find(r.job_id);
    if (it != all.end()) {
      const JobProgress& p = it->second;
      if (!a.wait && !dist::is_final(p.state)) {
        std::printf("sprayplan: submitted job %s: %s\n", r.job_id.c_str(), service_state_name(p.state));
        return 0;
      }
      char line[512];
      std::snprintf(line, sizeof line, "job %s: %s %s, patches %d/%d%s", r.job_id.c_str(), service_state_name(p.state),
                    p.phase.c_str(), p.patches_done, p.patches_total,
                    p.eta_s >= 0 ? (", about " + std::to_string(std::lround(p.eta_s)) + " s left").c_str() : "");
      if (!a.plan.quiet && line != last_line) {
        if (tty)
          std::fprintf(stderr, "\r\033[K%s", line);
        else
          std::fprintf(stderr, "%s\n", line);
        last_line = line;
      }
      if (dist::is_final(p.state)) {
        if (tty) std::fprintf(stderr, "\n");
        std::optional<JobResult> res = ep.result(r.job_id);
        if (!res) {
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
          continue;  // the result follows its final progress
        }
        if (res->state == ServiceState::kSucceeded) {
          write_result_texts(a.out_dir, res->guns_csv, res->report_json);
          std::printf(
              "sprayplan: wrote %s/{guns.csv,report.json}: job %s, %ld guns, %ld samples; reachable interior "
              "mean %.3f %%, max %.3f %%; %.2f s\n",
              a.out_dir.c_str(), r.job_id.c_str(), res->guns, res->samples, 100 * res->interior_mean_abs_rel_error,
              100 * res->interior_max_abs_rel_error, res->seconds);
          return 0;
        }
        const std::string msg = "job " + r.job_id + " " + service_state_name(res->state) + ": " + res->message;
        if (res->message.rfind("bad request", 0) == 0) throw usage_error(msg);
        throw environment_error(msg);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  throw environment_error("no answer from a service on domain " + std::to_string(a.domain) + " within " +
                          std::to_string(static_cast<int>(limit)) + " s (job " + r.job_id + ")");
}

int run_jobs(const JobsArguments& a) {
  dist::ServiceEndpoint ep(dds_options(a.domain, a.profile, a.security, "sprayplan jobs"),
                           dist::ServiceEndpoint::Role::kClient);
  const auto t0 = Clock::now();
  while (!ep.service_present() && seconds_since(t0) < a.wait_s)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (!ep.service_present()) {
    char wait[32];
    std::snprintf(wait, sizeof wait, "%g", a.wait_s);
    throw environment_error("no service on domain " + std::to_string(a.domain) + " within " + wait + " s" +
                            (a.security.empty() ? "" : " (or none that accepts this client's certificate)"));
  }
  // The durable states follow the match.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto& all = ep.progress();
  print_job_header(a.json);
  for (const auto& [id, p] : all)
    print_job({id, service_state_name(p.state), p.phase, p.patches_done, p.patches_total, p.objective, p.eta_s,
               p.queue_position, p.message},
              a.json);
  return 0;
}

int run_cancel(const CancelArguments& a) {
  dist::ServiceEndpoint ep(dds_options(a.domain, a.profile, a.security, "sprayplan cancel"),
                           dist::ServiceEndpoint::Role::kClient);
  ep.publish_cancel(a.job_id);
  const auto t0 = Clock::now();
  while (seconds_since(t0) < a.timeout_s) {
    const auto& all = ep.progress();
    auto it = all.find(a.job_id);
    if (it != all.end() && dist::is_final(it->second.state)) {
      std::printf("sprayplan: job %s: %s%s%s\n", a.job_id.c_str(), service_state_name(it->second.state),
                  it->second.message.empty() ? "" : ": ", it->second.message.c_str());
      return 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  throw environment_error("the service did not confirm the cancel of job " + a.job_id + " within " +
                          std::to_string(static_cast<int>(a.timeout_s)) + " s");
}

}  // namespace sprayplan::cli
