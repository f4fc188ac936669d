#include "dds_transport.h"

#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <unistd.h>

#include "dds_convert.h"
#include "sprayplan/error.h"
#include "sprayplan/localhost_profile.h"  // generated at configure time from deploy/profiles/localhost.xml
#include "sprayplanPubSubTypes.h"

namespace sprayplan::dist {

namespace fdds = eprosima::fastdds::dds;
namespace d = sprayplan::dds;
using eprosima::fastrtps::Duration_t;
using Handle = fdds::InstanceHandle_t;
using eprosima::fastrtps::types::ReturnCode_t;

const std::string& dds_localhost_profile_xml() {
  static const std::string xml(kLocalhostProfileXml);
  return xml;
}

bool DdsOptions::validate(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  // Fast DDS maps a domain id to UDP ports 7400 + 250·id + …: above 232 they pass 65535.
  if (domain_id < 0 || domain_id > 232) return fail("dds: domain id " + std::to_string(domain_id) + " is outside 0-232");
  if (!(lease_s >= 0.1 && lease_s <= 3600)) return fail("dds: lease_s must lie in [0.1, 3600] s");
  if (participant_name.size() > 200) return fail("dds: participant name longer than 200 characters");
  return true;
}

namespace {

// ---------------------------------------------------------------------------------------------
// Profiles. Fast DDS keeps loaded XML profiles in one process-wide registry and refuses a second
// profile of the same name, so one process loads one profile source (the built-in localhost
// profile or one file) and every transport of the process uses it.

constexpr const char* kParticipantProfile = "sprayplan_participant";

fdds::DomainParticipantQos participant_qos(const DdsOptions& o) {
  static std::mutex mutex;
  static std::string loaded;  // "" none yet, "<built-in localhost>" or the file's path
  const std::string source = o.profile_file.empty() ? std::string("<built-in localhost>") : o.profile_file;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  std::lock_guard<std::mutex> lock(mutex);
  if (loaded != source) {
    if (!o.profile_file.empty() && !std::ifstream(o.profile_file).good())
      throw environment_error("dds: cannot read the profile file " + o.profile_file);
    if (!loaded.empty())
      throw environment_error("dds: this process already uses the DDS profile " + loaded + "; it cannot also load " + source);
    const ReturnCode_t rc = o.profile_file.empty()
                                      ? factory->load_XML_profiles_string(dds_localhost_profile_xml().data(),
                                                                         dds_localhost_profile_xml().size())
                                      : factory->load_XML_profiles_file(o.profile_file);
    if (rc != ReturnCode_t::RETCODE_OK)
      throw environment_error("dds: the profile " + source + " is not a valid Fast DDS XML profile file");
    loaded = source;
  }
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(kParticipantProfile, qos) != ReturnCode_t::RETCODE_OK)
    throw environment_error("dds: the profile " + source + " has no participant profile named " + kParticipantProfile);
  return qos;
}

Duration_t seconds(double s) {
  const auto sec = static_cast<std::int32_t>(std::floor(s));
  return Duration_t(sec, static_cast<std::uint32_t>(std::lround((s - sec) * 1e9)));
}

// ---------------------------------------------------------------------------------------------
// Topics and their QoS. The QoS that the protocol's correctness rests on (reliability,
// durability, history, resource limits, memory policy, liveliness) are set here, in one place,
// for every profile: a plant's edited XML can change how bytes travel, never what the topics
// guarantee. See deploy/README.md for the table.

enum class TopicId { kJob, kTask, kAssignment, kResult, kWorkerStatus, kJobStatus };

struct TopicSpec {
  const char* name;
  std::function<fdds::TopicDataType*()> type;
  int reader_depth;  // KEEP_LAST depth per instance on the reader side
};

const TopicSpec& spec(TopicId t) {
  static const TopicSpec specs[] = {
      {"sprayplan/job", [] { return new d::JobDescriptionPubSubType(); }, 1},
      {"sprayplan/task", [] { return new d::PatchTaskPubSubType(); }, 1},
      {"sprayplan/assignment", [] { return new d::AssignmentPubSubType(); }, 1},
      // Several workers may answer the same patch (a reassignment races the first worker): the
      // reader keeps up to 8 per (job, patch) until the listener has taken them.
      {"sprayplan/result", [] { return new d::PatchResultPubSubType(); }, 8},
      {"sprayplan/worker_status", [] { return new d::WorkerStatusPubSubType(); }, 1},
      {"sprayplan/job_status", [] { return new d::JobStatusPubSubType(); }, 1},
  };
  return specs[static_cast<int>(t)];
}

// Resource limits: 0 is "unlimited" in Fast DDS 2.9 (-1 makes every write fail, and the default
// max_instances of 10 makes the 11th key's write fail silently). Per instance: the history depth.
// allocated_samples: how many payloads are preallocated (at the type's nominal size, which for
// unbounded sequences is small; PREALLOCATED_WITH_REALLOC grows a payload to a sample's size).
void set_limits(fdds::ResourceLimitsQosPolicy& r, int depth) {
  r.max_samples = 0;
  r.max_instances = 0;
  r.max_samples_per_instance = depth;
  r.allocated_samples = 4;
  r.extra_samples = 1;
}

fdds::DataWriterQos writer_qos(TopicId t, double lease_s) {
  fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.reliability().max_blocking_time = seconds(5);
  // TRANSIENT_LOCAL everywhere: a late joiner (a worker started after the job, a coordinator
  // restarted, a plant's monitor) gets the last sample of every live instance, and a write right
  // after matching cannot be lost (it can with VOLATILE).
  q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  // KEEP_LAST 1 per instance: a newer job description, task, assignment attempt, result or
  // status replaces the older one, and the writer never blocks on a slow reader.
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  set_limits(q.resource_limits(), 1);
  // PREALLOCATED (the fixed-size pool) makes write() fail silently above 1,376 bytes for these
  // unbounded types; PREALLOCATED_WITH_REALLOC grows a payload when a sample needs it.
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  // Unbounded types cannot use data sharing (zero copy); say so rather than rely on AUTO.
  q.data_sharing().off();
  // Unregistering an instance (end_job) disposes it: readers see NOT_ALIVE_DISPOSED.
  q.writer_data_lifecycle().autodispose_unregistered_instances = true;
  if (t == TopicId::kWorkerStatus) {
    // The worker's own liveliness, asserted by the middleware every lease/4: a worker whose
    // process is gone is noticed after about one lease even if its participant lingers.
    q.liveliness().kind = fdds::AUTOMATIC_LIVELINESS_QOS;
    q.liveliness().lease_duration = seconds(lease_s);
    q.liveliness().announcement_period = seconds(lease_s / 4);
  }
  return q;
}

fdds::DataReaderQos reader_qos(TopicId t) {
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = spec(t).reader_depth;
  set_limits(q.resource_limits(), spec(t).reader_depth);
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  q.data_sharing().off();
  // Liveliness: the reader requests nothing (infinite lease), so it matches any writer and
  // watches each writer's offered lease (the status writers' lease_s).
  return q;
}

// ---------------------------------------------------------------------------------------------
// One DomainParticipant with the six topics, a publisher and a subscriber. Entities are created
// and checked here and released in the destructor.

class Participant {
 public:
  Participant(const DdsOptions& o, const std::string& default_name) {
    std::string why;
    if (!o.validate(&why)) throw environment_error(why);
    fdds::DomainParticipantQos qos = participant_qos(o);
    qos.name(o.participant_name.empty() ? default_name : o.participant_name);
    // The lease: a participant not heard of for lease_s is removed (its endpoints unmatched),
    // announcements every lease/4 (the default lease is 20 s; the profiles say 2 s and 0.5 s).
    auto& disc = qos.wire_protocol().builtin.discovery_config;
    disc.leaseDuration = seconds(o.lease_s);
    disc.leaseDuration_announcementperiod = seconds(o.lease_s / 4);
    participant_ = fdds::DomainParticipantFactory::get_instance()->create_participant(
        static_cast<fdds::DomainId_t>(o.domain_id), qos, nullptr, fdds::StatusMask::none());
    if (!participant_)
      throw environment_error("dds: cannot create a participant on domain " + std::to_string(o.domain_id) +
                              " (check the profile's transports and that /dev/shm is writable)");
    try {
      for (int i = 0; i < 6; ++i) {
        const TopicSpec& s = spec(static_cast<TopicId>(i));
        fdds::TypeSupport type(s.type());
        if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK)
          throw environment_error(std::string("dds: cannot register the type of ") + s.name);
        topics_[i] = participant_->create_topic(s.name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
        if (!topics_[i]) throw environment_error(std::string("dds: cannot create the topic ") + s.name);
      }
      publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
      subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
      if (!publisher_ || !subscriber_) throw environment_error("dds: cannot create a publisher or subscriber");
    } catch (...) {
      release();
      throw;
    }
  }
  ~Participant() { release(); }
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  fdds::DataWriter* writer(TopicId t, double lease_s) {
    fdds::DataWriter* w = publisher_->create_datawriter(topics_[static_cast<int>(t)], writer_qos(t, lease_s));
    if (!w) throw environment_error(std::string("dds: cannot create a writer on ") + spec(t).name);
    return w;
  }
  fdds::DataReader* reader(TopicId t, fdds::DataReaderListener* listener, const fdds::StatusMask& mask) {
    fdds::DataReader* r =
        subscriber_->create_datareader(topics_[static_cast<int>(t)], reader_qos(t), listener, mask);
    if (!r) throw environment_error(std::string("dds: cannot create a reader on ") + spec(t).name);
    return r;
  }

  /// Deletes every entity (after which no listener runs any more). Idempotent.
  void release() noexcept {
    if (!participant_) return;
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
    participant_ = nullptr;
  }

 private:
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Topic* topics_[6] = {};
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
};

// A reader listener that forwards to a member function and never lets an exception out.
class Listener : public fdds::DataReaderListener {
 public:
  std::function<void(fdds::DataReader*)> data;
  std::function<void(const fdds::LivelinessChangedStatus&)> liveliness;
  std::function<void(const fdds::SubscriptionMatchedStatus&)> matched;

  void on_data_available(fdds::DataReader* r) override {
    if (data) guard([&] { data(r); });
  }
  void on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) override {
    if (liveliness) guard([&] { liveliness(s); });
  }
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
    if (matched) guard([&] { matched(s); });
  }

 private:
  template <class F>
  static void guard(F&& f) noexcept {
    try {
      f();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "sprayplan dds: error in a listener: %s\n", e.what());
    } catch (...) {
      std::fprintf(stderr, "sprayplan dds: unknown error in a listener\n");
    }
  }
};

// Takes every sample waiting in `reader` into the reused `sample` (reusing it keeps its buffers'
// pages: on big samples page faults dominate) and hands each to `f(sample, info)`.
template <class T, class F>
void take_all(fdds::DataReader* reader, T& sample, F&& f) {
  fdds::SampleInfo info;
  while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) f(sample, info);
}

void check_write(bool ok, const char* topic) {
  if (!ok) throw environment_error(std::string("dds: write on ") + topic + " failed");
}

template <class M>
void check_outgoing(const M& m, const char* what) {
  std::string why;
  if (!validate(m, &why)) throw std::invalid_argument(std::string("dds: refusing to publish an invalid ") + what + ": " + why);
}

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

// ---------------------------------------------------------------------------------------------
// Coordinator side.

class DdsCoordinatorTransport final : public CoordinatorTransport {
 public:
  explicit DdsCoordinatorTransport(const DdsOptions& o)
      : rejects_("coordinator"), dds_(o, "sprayplan coordinator " + host_name() + ":" + std::to_string(getpid())) {
    job_w_ = dds_.writer(TopicId::kJob, o.lease_s);
    task_w_ = dds_.writer(TopicId::kTask, o.lease_s);
    assignment_w_ = dds_.writer(TopicId::kAssignment, o.lease_s);
    job_status_w_ = dds_.writer(TopicId::kJobStatus, o.lease_s);
    result_l_.data = [this](fdds::DataReader* r) { on_results(r); };
    status_l_.data = [this](fdds::DataReader* r) { on_status(r); };
    status_l_.liveliness = [this](const fdds::LivelinessChangedStatus& s) {
      if (s.not_alive_count_change > 0) writer_lost(s.last_publication_handle);
      if (s.alive_count_change > 0) writer_back(s.last_publication_handle);
    };
    status_l_.matched = [this](const fdds::SubscriptionMatchedStatus& s) {
      if (s.current_count_change < 0) writer_lost(s.last_publication_handle);
    };
    result_r_ = dds_.reader(TopicId::kResult, &result_l_, fdds::StatusMask::data_available());
    fdds::StatusMask status_mask = fdds::StatusMask::data_available();
    status_mask << fdds::StatusMask::liveliness_changed() << fdds::StatusMask::subscription_matched();
    status_r_ = dds_.reader(TopicId::kWorkerStatus, &status_l_, status_mask);
  }

  ~DdsCoordinatorTransport() override { dds_.release(); }

  void publish_job(const JobDescription& job) override {
    check_outgoing(job, "job");
    if (!id_ok(job.job_id)) throw std::invalid_argument("dds: job id longer than 255 bytes");
    bool revived = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = jobs_.find(job.job_id);
      revived = it != jobs_.end() && it->second.ended;
    }
    note_job(job.job_id, true);
    d::JobDescription s = to_dds(job);
    check_write(job_w_->write(&s), "sprayplan/job");
    if (revived) write_status(job.job_id, false);  // the same id again is a new job
  }

  void publish_task(const PatchTask& task) override {
    check_outgoing(task, "task");
    if (!id_ok(task.job_id)) throw std::invalid_argument("dds: job id longer than 255 bytes");
    note_job(task.job_id, false);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_[task.job_id].tasks.insert(task.patch_id);
    }
    d::PatchTask s = to_dds(task);
    check_write(task_w_->write(&s), "sprayplan/task");
  }

  void publish_assignment(const Assignment& a) override {
    check_outgoing(a, "assignment");
    if (!id_ok(a.job_id) || !id_ok(a.worker_id)) throw std::invalid_argument("dds: id longer than 255 bytes");
    note_job(a.job_id, false);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_[a.job_id].assignments.insert(a.patch_id);
    }
    d::Assignment s = to_dds(a);
    check_write(assignment_w_->write(&s), "sprayplan/assignment");
  }

  void publish_status(const JobStatus& st) override {
    check_outgoing(st, "job status");
    JobStatus copy = st;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = jobs_.find(st.job_id);
      copy.data_released = it != jobs_.end() && it->second.ended;
      last_status_[st.job_id] = copy;
    }
    d::JobStatus s = to_dds(copy);
    check_write(job_status_w_->write(&s), "sprayplan/job_status");
  }

  std::vector<WorkerInfo> workers() override {
    std::lock_guard<std::mutex> lock(mutex_);
    seen_epoch_ = epoch_;
    std::vector<WorkerInfo> out;
    out.reserve(workers_.size());
    for (const auto& [id, w] : workers_) out.push_back(w.info);
    return out;
  }

  std::optional<PatchResult> wait_result(std::chrono::milliseconds timeout) override {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, timeout, [&] { return !results_.empty() || epoch_ != seen_epoch_; });
    if (!results_.empty()) {
      PatchResult r = std::move(results_.front());
      results_.pop_front();
      return r;
    }
    seen_epoch_ = epoch_;
    return std::nullopt;
  }

  void end_job(const std::string& job_id) override {
    Job job;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = jobs_.find(job_id);
      if (it == jobs_.end() || it->second.ended) return;
      it->second.ended = true;
      job = it->second;
      it->second.tasks.clear();
      it->second.assignments.clear();
      std::erase_if(results_, [&](const PatchResult& r) { return r.job_id == job_id; });
    }
    // The durable job status says so first: a worker that joins later learns it from there (the
    // disposals below may not reach late joiners once the writers have forgotten the samples).
    write_status(job_id, true);
    // Unregistering disposes (autodispose_unregistered_instances): the workers' readers see
    // NOT_ALIVE_DISPOSED, drop the data and report job_ended(); the writers forget the samples.
    // The job status instance stays: plants read the final state from it.
    d::JobDescription jk;
    jk.job_id(job_id);
    job_w_->unregister_instance(&jk, fdds::HANDLE_NIL);
    for (std::int32_t p : job.tasks) {
      d::PatchTask k;
      k.job_id(job_id);
      k.patch_id(p);
      task_w_->unregister_instance(&k, fdds::HANDLE_NIL);
    }
    for (std::int32_t p : job.assignments) {
      d::Assignment k;
      k.job_id(job_id);
      k.patch_id(p);
      assignment_w_->unregister_instance(&k, fdds::HANDLE_NIL);
    }
  }

  std::int64_t rejected() const override { return rejects_.count(); }

 private:
  struct Job {
    bool ended = false;
    std::set<std::int32_t> tasks, assignments;
  };

  /// Republishes the job's last status (or a bare one) with data_released set as given.
  void write_status(const std::string& job_id, bool released) {
    JobStatus st;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = last_status_.find(job_id);
      if (it != last_status_.end()) st = it->second;
      st.job_id = job_id;
      st.data_released = released;
      last_status_[job_id] = st;
    }
    d::JobStatus s = to_dds(st);
    check_write(job_status_w_->write(&s), "sprayplan/job_status");
  }
  struct Worker {
    WorkerInfo info;
    Handle writer;  // the status writer that last spoke for it
  };

  // The jobs whose results this transport hands out: those it published and has not ended.
  // A job id published again (publish_job) after end_job is a new job.
  void note_job(const std::string& job_id, bool revive) {
    std::lock_guard<std::mutex> lock(mutex_);
    Job& j = jobs_[job_id];
    if (revive) j.ended = false;
  }

  void on_results(fdds::DataReader* r) {
    std::lock_guard<std::mutex> take_lock(result_take_mutex_);
    bool any = false;
    take_all(r, result_sample_, [&](const d::PatchResult& s, const fdds::SampleInfo& info) {
      if (!info.valid_data) return;
      PatchResult m;
      std::string why;
      if (!from_dds(s, &m, &why)) return rejects_.reject("result", why);
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = jobs_.find(m.job_id);
      if (it == jobs_.end() || it->second.ended) return;  // another coordinator's or an ended job
      results_.push_back(std::move(m));
      any = true;
    });
    if (any) cv_.notify_all();
  }

  void on_status(fdds::DataReader* r) {
    std::lock_guard<std::mutex> take_lock(status_take_mutex_);
    bool changed = false;
    take_all(r, status_sample_, [&](const d::WorkerStatus& s, const fdds::SampleInfo& info) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!info.valid_data) {
        // The instance lost its writers or was disposed (the worker left): not alive.
        auto id = instance_worker_.find(info.instance_handle);
        if (id == instance_worker_.end()) return;
        auto w = workers_.find(id->second);
        if (w != workers_.end() && w->second.info.alive && info.instance_state != fdds::ALIVE_INSTANCE_STATE) {
          w->second.info.alive = false;
          changed = true;
        }
        return;
      }
      WorkerStatus m;
      std::string why;
      if (!from_dds(s, &m, &why)) return rejects_.reject("worker status", why);
      if (lost_writers_.count(info.publication_handle)) return;  // a stale sample of a dead writer
      instance_worker_[info.instance_handle] = m.worker_id;
      Worker& w = workers_[m.worker_id];
      const bool is_new = w.info.status.worker_id.empty();
      changed |= is_new || !w.info.alive || w.info.status.state != m.state;
      w.info.status = std::move(m);
      w.info.alive = true;
      w.writer = info.publication_handle;
    });
    if (changed) bump();
  }

  void writer_lost(const Handle& writer) {
    bool changed = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      lost_writers_.insert(writer);
      for (auto& [id, w] : workers_)
        if (w.writer == writer && w.info.alive) {
          w.info.alive = false;
          changed = true;
        }
    }
    if (changed) bump();
  }

  void writer_back(const Handle& writer) {
    bool changed = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      lost_writers_.erase(writer);
      for (auto& [id, w] : workers_)
        if (w.writer == writer && !w.info.alive) {
          w.info.alive = true;
          changed = true;
        }
    }
    if (changed) bump();
  }

  void bump() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++epoch_;
    }
    cv_.notify_all();
  }

  RejectLog rejects_;
  // State shared with the listeners (mutex_). DDS is never called with mutex_ held.
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::string, Job> jobs_;
  std::deque<PatchResult> results_;
  std::map<std::string, Worker> workers_;
  std::map<Handle, std::string> instance_worker_;
  std::set<Handle> lost_writers_;
  std::uint64_t epoch_ = 0, seen_epoch_ = 0;
  // Listener-side scratch samples, one per reader, reused between takes.
  std::mutex result_take_mutex_, status_take_mutex_;
  d::PatchResult result_sample_;
  d::WorkerStatus status_sample_;
  Listener result_l_, status_l_;
  // Last: destroyed first, so no listener runs once the members above go.
  Participant dds_;
  std::map<std::string, JobStatus> last_status_;  // per job, for end_job's republication
  fdds::DataWriter *job_w_ = nullptr, *task_w_ = nullptr, *assignment_w_ = nullptr, *job_status_w_ = nullptr;
  fdds::DataReader *result_r_ = nullptr, *status_r_ = nullptr;
};

// ---------------------------------------------------------------------------------------------
// Worker side.

class DdsWorkerTransport final : public WorkerTransport {
 public:
  DdsWorkerTransport(const DdsOptions& o, const std::string& worker_id)
      : worker_id_(worker_id), rejects_("worker " + worker_id), dds_(o, "sprayplan worker " + worker_id) {
    result_w_ = dds_.writer(TopicId::kResult, o.lease_s);
    status_w_ = dds_.writer(TopicId::kWorkerStatus, o.lease_s);
    job_l_.data = [this](fdds::DataReader* r) { on_jobs(r); };
    task_l_.data = [this](fdds::DataReader* r) { on_tasks(r); };
    assignment_l_.data = [this](fdds::DataReader* r) { on_assignments(r); };
    job_status_l_.data = [this](fdds::DataReader* r) { on_job_status(r); };
    const fdds::StatusMask data = fdds::StatusMask::data_available();
    // Jobs first: a task or assignment that arrives is then checked against the ended jobs.
    job_r_ = dds_.reader(TopicId::kJob, &job_l_, data);
    task_r_ = dds_.reader(TopicId::kTask, &task_l_, data);
    assignment_r_ = dds_.reader(TopicId::kAssignment, &assignment_l_, data);
    job_status_r_ = dds_.reader(TopicId::kJobStatus, &job_status_l_, data);
  }

  ~DdsWorkerTransport() override {
    // Leaving: dispose the status instance so the coordinator marks this worker gone at once
    // (a killed worker is noticed through liveliness instead).
    if (status_written_) {
      d::WorkerStatus k;
      k.worker_id(worker_id_);
      status_w_->unregister_instance(&k, fdds::HANDLE_NIL);
    }
    dds_.release();
  }

  void publish_status(const WorkerStatus& st) override {
    check_outgoing(st, "worker status");
    if (!id_ok(st.worker_id)) throw std::invalid_argument("dds: worker id longer than 255 bytes");
    d::WorkerStatus s = to_dds(st);
    check_write(status_w_->write(&s), "sprayplan/worker_status");
    status_written_ = true;
  }

  std::optional<Assignment> wait_assignment(std::chrono::milliseconds timeout) override {
    std::unique_lock<std::mutex> lock(mutex_);
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (true) {
      while (!assignments_.empty()) {
        Assignment a = std::move(assignments_.front());
        assignments_.pop_front();
        if (!ended_locked(a.job_id)) return a;
      }
      if (cv_.wait_until(lock, until) == std::cv_status::timeout && assignments_.empty()) return std::nullopt;
    }
  }

  std::shared_ptr<const JobDescription> job(const std::string& job_id) override {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = jobs_.find(job_id);
    return it == jobs_.end() ? nullptr : it->second;
  }

  std::shared_ptr<const PatchTask> task(const std::string& job_id, std::int32_t patch_id) override {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = tasks_.find({job_id, patch_id});
    return it == tasks_.end() ? nullptr : it->second;
  }

  void publish_result(const PatchResult& r) override {
    check_outgoing(r, "result");
    if (!id_ok(r.job_id) || !id_ok(r.worker_id)) throw std::invalid_argument("dds: id longer than 255 bytes");
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (ended_locked(r.job_id)) return;  // nobody listens any more
      results_written_.insert({r.job_id, r.patch_id});
    }
    d::PatchResult s = to_dds(r);
    check_write(result_w_->write(&s), "sprayplan/result");
  }

  bool job_ended(const std::string& job_id) override {
    std::lock_guard<std::mutex> lock(mutex_);
    return ended_locked(job_id);
  }

  std::int64_t rejected() const override { return rejects_.count(); }

 private:
  using PatchKey = std::pair<std::string, std::int32_t>;

  // The instance handle of a job id: the key hash its writer sends along, so a dispose is
  // recognised even when this worker never saw the job's data (it joined after end_job).
  Handle job_handle_locked(const std::string& job_id) {
    Handle h;
    if (!id_ok(job_id)) return h;
    d::JobDescription k;
    k.job_id(job_id);
    key_type_.getKey(&k, &h, false);
    return h;
  }
  bool ended_locked(const std::string& job_id) { return ended_.count(job_handle_locked(job_id)) > 0; }

  void on_jobs(fdds::DataReader* r) {
    std::lock_guard<std::mutex> take_lock(job_take_mutex_);
    std::vector<PatchKey> drop_results;
    take_all(r, job_sample_, [&](const d::JobDescription& s, const fdds::SampleInfo& info) {
      if (!info.valid_data) {
        if (info.instance_state != fdds::NOT_ALIVE_DISPOSED_INSTANCE_STATE) return;  // coordinator gone: keep
        std::lock_guard<std::mutex> lock(mutex_);
        auto id = job_ids_.find(info.instance_handle);
        if (id == job_ids_.end()) {
          ended_.insert(info.instance_handle);
          return;
        }
        release_locked(id->second, drop_results);
        return;
      }
      auto m = std::make_shared<JobDescription>();
      std::string why;
      if (!from_dds(s, m.get(), &why)) return rejects_.reject("job", why);
      std::lock_guard<std::mutex> lock(mutex_);
      job_ids_[info.instance_handle] = m->job_id;
      ended_.erase(info.instance_handle);  // the job id was published again: a new job
      jobs_[m->job_id] = std::move(m);
    });
    cv_.notify_all();
    // The worker's own results of an ended job: unregister them so its writer frees them.
    unregister_results(drop_results);
  }

  /// The job ended: forget its data and the results written for it (to be unregistered).
  void release_locked(const std::string& job_id, std::vector<PatchKey>& drop_results) {
    ended_.insert(job_handle_locked(job_id));
    jobs_.erase(job_id);
    std::erase_if(tasks_, [&](const auto& t) { return t.first.first == job_id; });
    std::erase_if(assignments_, [&](const Assignment& a) { return a.job_id == job_id; });
    for (auto it = results_written_.begin(); it != results_written_.end();)
      if (it->first == job_id) {
        drop_results.push_back(*it);
        it = results_written_.erase(it);
      } else {
        ++it;
      }
  }

  void unregister_results(const std::vector<PatchKey>& keys) {
    for (const PatchKey& k : keys) {
      d::PatchResult key;
      key.job_id(k.first);
      key.patch_id(k.second);
      result_w_->unregister_instance(&key, fdds::HANDLE_NIL);
    }
  }

  void on_job_status(fdds::DataReader* r) {
    std::lock_guard<std::mutex> take_lock(job_status_take_mutex_);
    std::vector<PatchKey> drop_results;
    take_all(r, job_status_sample_, [&](const d::JobStatus& s, const fdds::SampleInfo& info) {
      if (!info.valid_data) return;
      JobStatus m;
      std::string why;
      if (!from_dds(s, &m, &why)) return rejects_.reject("job status", why);
      std::lock_guard<std::mutex> lock(mutex_);
      if (m.data_released) release_locked(m.job_id, drop_results);
    });
    cv_.notify_all();
    unregister_results(drop_results);
  }

  void on_tasks(fdds::DataReader* r) {
    std::lock_guard<std::mutex> take_lock(task_take_mutex_);
    take_all(r, task_sample_, [&](const d::PatchTask& s, const fdds::SampleInfo& info) {
      if (!info.valid_data) {
        if (info.instance_state != fdds::NOT_ALIVE_DISPOSED_INSTANCE_STATE) return;
        std::lock_guard<std::mutex> lock(mutex_);
        auto key = task_keys_.find(info.instance_handle);
        if (key == task_keys_.end()) return;
        tasks_.erase(key->second);
        task_keys_.erase(key);
        return;
      }
      auto m = std::make_shared<PatchTask>();
      std::string why;
      if (!from_dds(s, m.get(), &why)) return rejects_.reject("task", why);
      std::lock_guard<std::mutex> lock(mutex_);
      const Handle jh = job_handle_locked(m->job_id);
      job_ids_[jh] = m->job_id;
      if (ended_.count(jh)) return;
      PatchKey key{m->job_id, m->patch_id};
      task_keys_[info.instance_handle] = key;
      tasks_[key] = std::move(m);
    });
  }

  void on_assignments(fdds::DataReader* r) {
    std::lock_guard<std::mutex> take_lock(assignment_take_mutex_);
    bool any = false;
    take_all(r, assignment_sample_, [&](const d::Assignment& s, const fdds::SampleInfo& info) {
      if (!info.valid_data) return;  // disposal: the job ended; on_jobs cleans up
      Assignment m;
      std::string why;
      if (!from_dds(s, &m, &why)) return rejects_.reject("assignment", why);
      std::lock_guard<std::mutex> lock(mutex_);
      // A newer attempt for the same patch supersedes a queued older one, to whomever it goes.
      std::erase_if(assignments_, [&](const Assignment& a) { return a.job_id == m.job_id && a.patch_id == m.patch_id; });
      if (m.worker_id != worker_id_ || ended_locked(m.job_id)) return;
      assignments_.push_back(std::move(m));
      any = true;
    });
    if (any) cv_.notify_all();
  }

  const std::string worker_id_;
  RejectLog rejects_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::string, std::shared_ptr<const JobDescription>> jobs_;
  std::map<PatchKey, std::shared_ptr<const PatchTask>> tasks_;
  std::deque<Assignment> assignments_;
  std::map<Handle, std::string> job_ids_;  // job instance handle -> job id, from jobs and tasks seen
  std::map<Handle, PatchKey> task_keys_;
  std::set<Handle> ended_;                 // disposed job instances
  std::set<PatchKey> results_written_;
  d::JobDescriptionPubSubType key_type_;   // private: the registered one is used by DDS threads
  bool status_written_ = false;
  std::mutex job_take_mutex_, task_take_mutex_, assignment_take_mutex_, job_status_take_mutex_;
  d::JobStatus job_status_sample_;
  d::JobDescription job_sample_;
  d::PatchTask task_sample_;
  d::Assignment assignment_sample_;
  Listener job_l_, task_l_, assignment_l_, job_status_l_;
  Participant dds_;
  fdds::DataWriter *result_w_ = nullptr, *status_w_ = nullptr;
  fdds::DataReader *job_r_ = nullptr, *task_r_ = nullptr, *assignment_r_ = nullptr, *job_status_r_ = nullptr;
};

}  // namespace

std::unique_ptr<CoordinatorTransport> make_dds_coordinator_transport(const DdsOptions& options) {
  return std::make_unique<DdsCoordinatorTransport>(options);
}

std::unique_ptr<WorkerTransport> make_dds_worker_transport(const DdsOptions& options, const std::string& worker_id) {
  if (!id_ok(worker_id)) throw std::invalid_argument("dds: worker id empty or longer than 255 bytes");
  return std::make_unique<DdsWorkerTransport>(options, worker_id);
}

}  // namespace sprayplan::dist
