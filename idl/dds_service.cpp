#include "dds_service.h"

#include <unistd.h>

#include <cmath>
#include <deque>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "dds_convert.h"
#include "dds_participant.h"
#include "dds_security.h"
#include "sprayplan/error.h"
#include "sprayplanPubSubTypes.h"

namespace sprayplan::dist {

namespace fdds = eprosima::fastdds::dds;
namespace d = sprayplan::dds;
using eprosima::fastrtps::types::ReturnCode_t;

const char* service_state_name(ServiceState s) {
  switch (s) {
    case ServiceState::kQueued:
      return "QUEUED";
    case ServiceState::kRunning:
      return "RUNNING";
    case ServiceState::kSucceeded:
      return "SUCCEEDED";
    case ServiceState::kFailed:
      return "FAILED";
    case ServiceState::kCancelled:
      return "CANCELLED";
  }
  return "UNKNOWN";
}

namespace {

constexpr std::uint32_t kServiceProtocolVersion = 1;

// The plant-facing topics carry what a plant reads and writes: each QoS here is part of the
// contract (deploy/README.md), set in code like the protocol's own topics.
fdds::DataWriterQos writer_qos() {
  fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.reliability().max_blocking_time = {5, 0};
  q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.resource_limits().max_samples = 0;  // 0: unlimited (see dds_transport.cpp)
  q.resource_limits().max_instances = 0;
  q.resource_limits().max_samples_per_instance = 1;
  q.resource_limits().allocated_samples = 4;
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  q.data_sharing().off();
  q.writer_data_lifecycle().autodispose_unregistered_instances = true;
  // A sample that reaches a reader before the reader has matched its writer (a cancel or a
  // request written at once by a client, the history a late reader gets) is repaired at the
  // writer's next heartbeat: at Fast DDS's default of 3 s, `sprayplan cancel` took 3.4-3.6 s in
  // 4 of 80 runs (0.2-0.95 s otherwise). Heartbeats go only while a reader has not acknowledged.
  q.reliable_writer_qos().times.heartbeatPeriod = {0, 250000000};
  return q;
}

fdds::DataReaderQos reader_qos() {
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.resource_limits().max_samples = 0;
  q.resource_limits().max_instances = 0;
  q.resource_limits().max_samples_per_instance = 1;
  q.resource_limits().allocated_samples = 4;
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  q.data_sharing().off();
  return q;
}

std::vector<double> flat(const Eigen::MatrixXd& m) {
  std::vector<double> out(static_cast<size_t>(m.size()));
  for (Index i = 0; i < m.rows(); ++i)
    for (Index k = 0; k < m.cols(); ++k) out[static_cast<size_t>(i * m.cols() + k)] = m(i, k);
  return out;
}

bool request_from_dds(const d::JobRequest& in, JobRequest* out, std::string* why) {
  if (in.protocol_version() != kServiceProtocolVersion) {
    *why = "protocol version " + std::to_string(in.protocol_version()) + ", this service speaks " +
           std::to_string(kServiceProtocolVersion);
    return false;
  }
  const auto& v = in.workpiece().vertices();
  const auto& f = in.workpiece().faces();
  const auto& t = in.workpiece().vertex_target_mm();
  if (v.size() % 3 != 0 || f.size() % 3 != 0) {
    *why = "the workpiece's vertices and faces must be flattened #n x 3 arrays";
    return false;
  }
  const Index nv = static_cast<Index>(v.size() / 3), nf = static_cast<Index>(f.size() / 3);
  if (nv < 3 || nf < 1) {
    *why = "the workpiece has no triangle";
    return false;
  }
  if (!t.empty() && static_cast<Index>(t.size()) != nv) {
    *why = "vertex_target_mm has " + std::to_string(t.size()) + " values for " + std::to_string(nv) + " vertices";
    return false;
  }
  for (double x : v)
    if (!std::isfinite(x)) {
      *why = "the workpiece has a non-finite vertex coordinate";
      return false;
    }
  for (std::int32_t k : f)
    if (k < 0 || k >= nv) {
      *why = "a face refers to vertex " + std::to_string(k) + " of " + std::to_string(nv);
      return false;
    }
  for (double x : t)
    if (!std::isfinite(x) || x < 0) {
      *why = "vertex_target_mm must be finite and >= 0";
      return false;
    }
  if (in.options_json().size() > (1u << 20)) {
    *why = "options_json is longer than 1 MiB";
    return false;
  }
  out->job_id = in.job_id();
  out->options_json = in.options_json();
  out->client = in.client();
  out->workpiece.vertices.resize(nv, 3);
  out->workpiece.faces.resize(nf, 3);
  for (Index i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) out->workpiece.vertices(i, k) = v[3 * static_cast<size_t>(i) + static_cast<size_t>(k)];
  for (Index i = 0; i < nf; ++i)
    for (int k = 0; k < 3; ++k) out->workpiece.faces(i, k) = f[3 * static_cast<size_t>(i) + static_cast<size_t>(k)];
  if (!t.empty()) out->workpiece.vertex_target_mm = Eigen::Map<const Eigen::VectorXd>(t.data(), nv);
  return true;
}

}  // namespace

struct ServiceEndpoint::Impl {
  Role role;
  int keep_results;
  RejectLog rejects;
  fdds::DomainParticipant* participant = nullptr;
  fdds::Publisher* publisher = nullptr;
  fdds::Subscriber* subscriber = nullptr;
  fdds::Topic *request_t = nullptr, *cancel_t = nullptr, *progress_t = nullptr, *result_t = nullptr;
  fdds::DataWriter *request_w = nullptr, *cancel_w = nullptr, *progress_w = nullptr, *result_w = nullptr;
  fdds::DataReader *request_r = nullptr, *cancel_r = nullptr, *progress_r = nullptr, *result_r = nullptr;
  std::map<std::string, JobProgress> progress;
  std::map<std::string, JobResult> results;
  std::deque<std::string> result_order;  // service: the jobs whose results the writer keeps

  Impl(Role r, int keep) : role(r), keep_results(keep), rejects(r == Role::kService ? "service" : "client") {}

  fdds::Topic* topic(const char* name, fdds::TopicDataType* type) {
    // No XTypes type information in discovery for the plant-facing topics: Cyclone DDS 0.10
    // rejects the TYPE_INFORMATION parameter Fast DDS 2.9 sends ("invalid parameter list ...
    // pid 75 (TYPE_INFORMATION) invalid") and with it the whole endpoint, so a Cyclone client
    // never matched. Without it both sides match by topic and type name (deploy/README.md).
    type->auto_fill_type_information(false);
    type->auto_fill_type_object(false);
    fdds::TypeSupport ts(type);
    if (ts.register_type(participant) != ReturnCode_t::RETCODE_OK)
      throw environment_error(std::string("dds: cannot register the type of ") + name);
    fdds::Topic* t = participant->create_topic(name, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (!t) throw environment_error(std::string("dds: cannot create the topic ") + name);
    return t;
  }
  // A plant's XML may override a topic's QoS by profile name: a <data_writer> or <data_reader>
  // profile named like the topic ("sprayplan/job_result") is used instead of the code's. The
  // settings whose wrong value fails silently in Fast DDS 2.9 (memory policy, resource limits,
  // data sharing) stay the code's.
  template <class Q>
  static void keep_safe(Q& q) {
    q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
    q.data_sharing().off();
    q.resource_limits().max_samples = 0;
    q.resource_limits().max_instances = 0;
    q.resource_limits().max_samples_per_instance =
        q.history().kind == fdds::KEEP_LAST_HISTORY_QOS ? std::max(1, q.history().depth) : 0;
    q.resource_limits().allocated_samples = 4;
  }
  std::vector<std::string> overridden;

  fdds::DataWriter* writer(fdds::Topic* t) {
    fdds::DataWriterQos q = writer_qos();
    if (publisher->get_datawriter_qos_from_profile(t->get_name(), q) == ReturnCode_t::RETCODE_OK) {
      keep_safe(q);
      overridden.push_back(t->get_name() + " writer");
    } else {
      q = writer_qos();
    }
    fdds::DataWriter* w = publisher->create_datawriter(t, q);
    if (!w) throw environment_error("dds: cannot create a writer on " + t->get_name());
    return w;
  }
  fdds::DataReader* reader(fdds::Topic* t) {
    fdds::DataReaderQos q = reader_qos();
    if (subscriber->get_datareader_qos_from_profile(t->get_name(), q) == ReturnCode_t::RETCODE_OK) {
      keep_safe(q);
      overridden.push_back(t->get_name() + " reader");
    } else {
      q = reader_qos();
    }
    fdds::DataReader* r = subscriber->create_datareader(t, q);
    if (!r) throw environment_error("dds: cannot create a reader on " + t->get_name());
    return r;
  }
  void release() noexcept {
    if (!participant) return;
    participant->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant);
    participant = nullptr;
  }

  void take_progress() {
    d::JobProgress s;
    fdds::SampleInfo info;
    while (progress_r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (s.protocol_version() != kServiceProtocolVersion || !id_ok(s.job_id()) || s.state() > d::SERVICE_CANCELLED) {
        rejects.reject("job progress", "bad version, id or state");
        continue;
      }
      JobProgress p;
      p.job_id = s.job_id();
      p.state = static_cast<ServiceState>(s.state());
      p.phase = s.phase();
      p.patches_done = static_cast<int>(s.patches_done());
      p.patches_total = static_cast<int>(s.patches_total());
      p.objective = s.objective();
      p.eta_s = s.eta_s();
      p.queue_position = s.queue_position();
      p.message = s.message();
      progress[p.job_id] = std::move(p);
    }
  }
  void take_results() {
    d::JobResult s;
    fdds::SampleInfo info;
    while (result_r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (s.protocol_version() != kServiceProtocolVersion || !id_ok(s.job_id()) || s.state() > d::SERVICE_CANCELLED) {
        rejects.reject("job result", "bad version, id or state");
        continue;
      }
      JobResult r;
      r.job_id = s.job_id();
      r.state = static_cast<ServiceState>(s.state());
      r.message = s.message();
      r.guns_csv = s.guns_csv();
      r.report_json = s.report_json();
      r.guns = s.guns();
      r.samples = s.samples();
      r.interior_mean_abs_rel_error = s.interior_mean_abs_rel_error();
      r.interior_max_abs_rel_error = s.interior_max_abs_rel_error();
      r.seconds = s.seconds();
      results[r.job_id] = std::move(r);
    }
  }
};

ServiceEndpoint::ServiceEndpoint(const DdsOptions& o, Role role, int keep_results)
    : impl_(std::make_unique<Impl>(role, keep_results)) {
  std::string why;
  if (!o.validate(&why)) throw environment_error(why);
  if (keep_results < 1) throw environment_error("dds: keep_results must be >= 1");
  fdds::DomainParticipantQos qos = dds_participant_qos(o);
  qos.name(o.participant_name.empty() ? std::string(role == Role::kService ? "sprayplan service" : "sprayplan client") +
                                            " " + std::to_string(getpid())
                                      : o.participant_name);
  Impl& m = *impl_;
  m.participant = fdds::DomainParticipantFactory::get_instance()->create_participant(
      static_cast<fdds::DomainId_t>(o.domain_id), qos, o.security_dir.empty() ? nullptr : security_listener(),
      fdds::StatusMask::none());
  if (!m.participant)
    throw environment_error("dds: cannot create a participant on domain " + std::to_string(o.domain_id));
  try {
    m.request_t = m.topic("sprayplan/job_request", new d::JobRequestPubSubType());
    m.cancel_t = m.topic("sprayplan/job_cancel", new d::JobCancelPubSubType());
    m.progress_t = m.topic("sprayplan/job_progress", new d::JobProgressPubSubType());
    m.result_t = m.topic("sprayplan/job_result", new d::JobResultPubSubType());
    m.publisher = m.participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    m.subscriber = m.participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (!m.publisher || !m.subscriber) throw environment_error("dds: cannot create a publisher or subscriber");
    if (role == Role::kService) {
      m.progress_w = m.writer(m.progress_t);
      m.result_w = m.writer(m.result_t);
      m.request_r = m.reader(m.request_t);
      m.cancel_r = m.reader(m.cancel_t);
    } else {
      m.request_w = m.writer(m.request_t);
      m.cancel_w = m.writer(m.cancel_t);
      m.progress_r = m.reader(m.progress_t);
      m.result_r = m.reader(m.result_t);
    }
  } catch (...) {
    m.release();
    throw;
  }
}

ServiceEndpoint::~ServiceEndpoint() { impl_->release(); }

std::vector<JobRequest> ServiceEndpoint::take_requests(std::vector<BadRequest>* bad) {
  std::vector<JobRequest> out;
  d::JobRequest s;
  fdds::SampleInfo info;
  while (impl_->request_r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    if (s.job_id().empty() || !id_ok(s.job_id())) {
      impl_->rejects.reject("job request", "a job id empty or longer than 255 bytes: cannot be answered");
      continue;
    }
    JobRequest r;
    std::string why;
    if (!request_from_dds(s, &r, &why)) {
      impl_->rejects.reject("job request", why);
      if (bad) bad->push_back({s.job_id(), why});
      continue;
    }
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<std::string> ServiceEndpoint::take_cancels() {
  std::vector<std::string> out;
  d::JobCancel s;
  fdds::SampleInfo info;
  while (impl_->cancel_r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK)
    if (info.valid_data && id_ok(s.job_id())) out.push_back(s.job_id());
  return out;
}

void ServiceEndpoint::publish_progress(const JobProgress& p) {
  if (!id_ok(p.job_id)) throw std::invalid_argument("dds: job id empty or longer than 255 bytes");
  d::JobProgress s;
  s.job_id(p.job_id);
  s.protocol_version(kServiceProtocolVersion);
  s.state(static_cast<d::ServiceState>(p.state));
  s.phase(p.phase);
  s.patches_done(static_cast<std::uint32_t>(std::max(0, p.patches_done)));
  s.patches_total(static_cast<std::uint32_t>(std::max(0, p.patches_total)));
  s.objective(p.objective);
  s.eta_s(p.eta_s);
  s.queue_position(p.queue_position);
  s.message(p.message);
  if (!impl_->progress_w->write(&s)) throw environment_error("dds: write on sprayplan/job_progress failed");
}

void ServiceEndpoint::publish_result(const JobResult& r) {
  if (!id_ok(r.job_id)) throw std::invalid_argument("dds: job id empty or longer than 255 bytes");
  d::JobResult s;
  s.job_id(r.job_id);
  s.protocol_version(kServiceProtocolVersion);
  s.state(static_cast<d::ServiceState>(r.state));
  s.message(r.message);
  s.guns_csv(r.guns_csv);
  s.report_json(r.report_json);
  s.guns(static_cast<std::uint32_t>(r.guns));
  s.samples(static_cast<std::uint32_t>(r.samples));
  s.interior_mean_abs_rel_error(r.interior_mean_abs_rel_error);
  s.interior_max_abs_rel_error(r.interior_max_abs_rel_error);
  s.seconds(r.seconds);
  if (!impl_->result_w->write(&s)) throw environment_error("dds: write on sprayplan/job_result failed");
  std::deque<std::string>& order = impl_->result_order;
  std::erase(order, r.job_id);
  order.push_back(r.job_id);
  // The last K jobs stay durable; older ones are unregistered (and so disposed) so the writer's
  // memory stays bounded on a service that runs for months.
  while (static_cast<int>(order.size()) > impl_->keep_results) {
    d::JobResult k;
    k.job_id(order.front());
    impl_->result_w->unregister_instance(&k, fdds::HANDLE_NIL);
    order.pop_front();
  }
}

void ServiceEndpoint::publish_request(const JobRequest& r) {
  if (!id_ok(r.job_id)) throw std::invalid_argument("dds: job id empty or longer than 255 bytes");
  d::JobRequest s;
  s.job_id(r.job_id);
  s.protocol_version(kServiceProtocolVersion);
  s.workpiece().vertices(flat(r.workpiece.vertices));
  std::vector<std::int32_t> faces(static_cast<size_t>(r.workpiece.faces.size()));
  for (Index i = 0; i < r.workpiece.faces.rows(); ++i)
    for (int k = 0; k < 3; ++k) faces[3 * static_cast<size_t>(i) + static_cast<size_t>(k)] = r.workpiece.faces(i, k);
  s.workpiece().faces(faces);
  if (r.workpiece.vertex_target_mm.size() > 0)
    s.workpiece().vertex_target_mm(
        std::vector<double>(r.workpiece.vertex_target_mm.data(),
                            r.workpiece.vertex_target_mm.data() + r.workpiece.vertex_target_mm.size()));
  s.options_json(r.options_json);
  s.client(r.client);
  if (!impl_->request_w->write(&s)) throw environment_error("dds: write on sprayplan/job_request failed");
}

void ServiceEndpoint::publish_cancel(const std::string& job_id) {
  if (!id_ok(job_id)) throw std::invalid_argument("dds: job id empty or longer than 255 bytes");
  d::JobCancel s;
  s.job_id(job_id);
  s.protocol_version(kServiceProtocolVersion);
  if (!impl_->cancel_w->write(&s)) throw environment_error("dds: write on sprayplan/job_cancel failed");
}

const std::map<std::string, JobProgress>& ServiceEndpoint::progress() {
  impl_->take_progress();
  return impl_->progress;
}

std::optional<JobResult> ServiceEndpoint::result(const std::string& job_id) {
  impl_->take_results();
  auto it = impl_->results.find(job_id);
  if (it == impl_->results.end()) return std::nullopt;
  return it->second;
}

bool ServiceEndpoint::service_present() {
  fdds::SubscriptionMatchedStatus s;
  impl_->progress_r->get_subscription_matched_status(s);
  return s.current_count > 0;
}

std::int64_t ServiceEndpoint::rejected() const { return impl_->rejects.count(); }

const std::vector<std::string>& ServiceEndpoint::overridden_qos() const { return impl_->overridden; }

}  // namespace sprayplan::dist
