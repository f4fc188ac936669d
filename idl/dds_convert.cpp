#include "dds_convert.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace sprayplan::dist {

namespace d = sprayplan::dds;

namespace {

bool fail(std::string* why, const std::string& text) {
  if (why) *why = text;
  return false;
}

// Flattens a row-major #n × 3 matrix (Points, Triangles) or a vector.
template <class M>
std::vector<typename M::Scalar> flat(const M& m) {
  static_assert(M::IsRowMajor || M::ColsAtCompileTime == 1, "row-major rows or a vector");
  return std::vector<typename M::Scalar>(m.data(), m.data() + m.size());
}

template <class M, class T>
void unflat3(const std::vector<T>& v, M* m) {
  m->resize(static_cast<Eigen::Index>(v.size() / 3), 3);
  std::copy(v.begin(), v.end(), m->data());
}

void unflat(const std::vector<double>& v, Eigen::VectorXd* m) {
  m->resize(static_cast<Eigen::Index>(v.size()));
  std::copy(v.begin(), v.end(), m->data());
}

bool version_ok(std::uint32_t v, const char* what, std::string* why) {
  if (v == kProtocolVersion) return true;
  return fail(why, std::string(what) + ": protocol version " + std::to_string(v) + ", expected " +
                       std::to_string(kProtocolVersion));
}

bool bools_ok(const std::vector<std::uint8_t>& v) {
  return std::all_of(v.begin(), v.end(), [](std::uint8_t b) { return b <= 1; });
}

}  // namespace

bool id_ok(const std::string& id) { return !id.empty() && id.size() <= kMaxIdLength; }

// ---------------------------------------------------------------------------------------------
// To DDS

d::JobDescription to_dds(const JobDescription& m) {
  d::JobDescription o;
  o.job_id(m.job_id);
  o.protocol_version(m.protocol_version);
  o.workpiece().vertices(flat(m.workpiece.vertices));
  o.workpiece().faces(flat(m.workpiece.faces));
  o.workpiece().vertex_target_mm(flat(m.workpiece.vertex_target_mm));
  const SolveSettings& s = m.settings;
  d::SolveSettings& t = o.settings();
  t.options_json(s.options_json);
  t.profile_h_per_sr(s.profile_h_per_sr);
  t.efficiency_zeta(s.efficiency_zeta);
  o.patches(m.patches);
  return o;
}

d::PatchTask to_dds(const PatchTask& m) {
  d::PatchTask o;
  o.job_id(m.job_id);
  o.patch_id(m.patch_id);
  o.protocol_version(m.protocol_version);
  o.sample_ids(m.sample_ids);
  o.sample_position(flat(m.sample_position));
  o.sample_normal(flat(m.sample_normal));
  o.target_mm(flat(m.target_mm));
  o.background_mm(flat(m.background_mm));
  o.interior(m.interior);
  o.owned_samples(m.owned_samples);
  o.start_distance_mm(flat(m.start_distance_mm));
  o.start_time_s(flat(m.start_time_s));
  o.start_scale(m.start_scale);
  o.levels().reserve(m.levels.size());
  for (const PatchTask::Level& l : m.levels) {
    d::GunLevel g;
    g.spacing_mm(l.spacing_mm);
    g.gun_ids(l.gun_ids);
    g.base(flat(l.base));
    g.direction(flat(l.direction));
    g.on_strip(l.on_strip);
    g.distance_lo_mm(flat(l.distance_lo_mm));
    g.distance_hi_mm(flat(l.distance_hi_mm));
    g.owned_guns(l.owned_guns);
    o.levels().push_back(std::move(g));
  }
  return o;
}

d::Assignment to_dds(const Assignment& m) {
  d::Assignment o;
  o.job_id(m.job_id);
  o.patch_id(m.patch_id);
  o.protocol_version(kProtocolVersion);
  o.worker_id(m.worker_id);
  o.attempt(m.attempt);
  return o;
}

d::PatchResult to_dds(const PatchResult& m) {
  d::PatchResult o;
  o.job_id(m.job_id);
  o.patch_id(m.patch_id);
  o.protocol_version(m.protocol_version);
  o.worker_id(m.worker_id);
  o.attempt(m.attempt);
  o.ok(m.ok);
  o.error(m.error);
  o.gun_ids(m.gun_ids);
  o.distance_mm(flat(m.distance_mm));
  o.time_s(flat(m.time_s));
  o.sample_ids(m.sample_ids);
  o.weight(flat(m.weight));
  o.pairs(m.pairs);
  o.iterations(m.iterations);
  o.objective(m.objective);
  o.kept_wls_round(m.kept_wls_round);
  o.visibility_s(m.visibility_s);
  o.solve_s(m.solve_s);
  o.total_s(m.total_s);
  return o;
}

d::WorkerStatus to_dds(const WorkerStatus& m) {
  d::WorkerStatus o;
  o.worker_id(m.worker_id);
  o.protocol_version(kProtocolVersion);
  o.host(m.host);
  o.threads(m.threads);
  o.state(static_cast<d::WorkerState>(static_cast<std::int32_t>(m.state)));
  o.job_id(m.job_id);
  o.patch_id(m.patch_id);
  o.visibility(m.visibility);
  return o;
}

d::JobStatus to_dds(const JobStatus& m) {
  d::JobStatus o;
  o.job_id(m.job_id);
  o.protocol_version(kProtocolVersion);
  o.state(static_cast<d::JobState>(static_cast<std::int32_t>(m.state)));
  o.phase(m.phase);
  o.patches_total(static_cast<std::uint32_t>(std::max(0, m.patches_total)));
  o.patches_done(static_cast<std::uint32_t>(std::max(0, m.patches_done)));
  o.objective(m.objective);
  o.message(m.message);
  o.data_released(m.data_released);
  return o;
}

// ---------------------------------------------------------------------------------------------
// From DDS: DDS-form checks first, then the protocol's validate().

bool from_dds(const d::JobDescription& in, JobDescription* out, std::string* why) {
  if (!version_ok(in.protocol_version(), "job", why)) return false;
  if (!id_ok(in.job_id())) return fail(why, "job: job id empty or longer than 255 bytes");
  const d::WorkpieceMesh& w = in.workpiece();
  if (w.vertices().size() % 3 != 0 || w.faces().size() % 3 != 0)
    return fail(why, "job " + in.job_id() + ": vertex or face array length not a multiple of 3");
  if (!w.vertex_target_mm().empty() && w.vertex_target_mm().size() * 3 != w.vertices().size())
    return fail(why, "job " + in.job_id() + ": vertex targets of the wrong length");
  JobDescription m;
  m.protocol_version = in.protocol_version();
  m.job_id = in.job_id();
  unflat3(w.vertices(), &m.workpiece.vertices);
  unflat3(w.faces(), &m.workpiece.faces);
  unflat(w.vertex_target_mm(), &m.workpiece.vertex_target_mm);
  const d::SolveSettings& t = in.settings();
  SolveSettings& s = m.settings;
  s.options_json = t.options_json();
  s.profile_h_per_sr = t.profile_h_per_sr();
  s.efficiency_zeta = t.efficiency_zeta();
  m.patches = in.patches();
  if (!validate(m, why)) return false;
  *out = std::move(m);
  return true;
}

bool from_dds(const d::PatchTask& in, PatchTask* out, std::string* why) {
  const std::string at = "task " + in.job_id() + "/" + std::to_string(in.patch_id());
  if (!version_ok(in.protocol_version(), "task", why)) return false;
  if (!id_ok(in.job_id())) return fail(why, "task: job id empty or longer than 255 bytes");
  if (in.sample_position().size() % 3 != 0 || in.sample_normal().size() % 3 != 0)
    return fail(why, at + ": sample position or normal array length not a multiple of 3");
  if (!bools_ok(in.interior())) return fail(why, at + ": interior flags other than 0 and 1");
  PatchTask m;
  m.protocol_version = in.protocol_version();
  m.job_id = in.job_id();
  m.patch_id = in.patch_id();
  m.sample_ids = in.sample_ids();
  unflat3(in.sample_position(), &m.sample_position);
  unflat3(in.sample_normal(), &m.sample_normal);
  unflat(in.target_mm(), &m.target_mm);
  unflat(in.background_mm(), &m.background_mm);
  m.interior = in.interior();
  m.owned_samples = in.owned_samples();
  unflat(in.start_distance_mm(), &m.start_distance_mm);
  unflat(in.start_time_s(), &m.start_time_s);
  m.start_scale = in.start_scale();
  m.levels.resize(in.levels().size());
  for (std::size_t l = 0; l < in.levels().size(); ++l) {
    const d::GunLevel& g = in.levels()[l];
    if (g.base().size() % 3 != 0 || g.direction().size() % 3 != 0)
      return fail(why, at + ": gun array length of level " + std::to_string(l) + " not a multiple of 3");
    if (!bools_ok(g.on_strip())) return fail(why, at + ": strip flags other than 0 and 1");
    PatchTask::Level& t = m.levels[l];
    t.spacing_mm = g.spacing_mm();
    t.gun_ids = g.gun_ids();
    unflat3(g.base(), &t.base);
    unflat3(g.direction(), &t.direction);
    t.on_strip = g.on_strip();
    unflat(g.distance_lo_mm(), &t.distance_lo_mm);
    unflat(g.distance_hi_mm(), &t.distance_hi_mm);
    t.owned_guns = g.owned_guns();
  }
  if (!validate(m, why)) return false;
  *out = std::move(m);
  return true;
}

bool from_dds(const d::Assignment& in, Assignment* out, std::string* why) {
  if (!version_ok(in.protocol_version(), "assignment", why)) return false;
  if (!id_ok(in.job_id()) || !id_ok(in.worker_id()))
    return fail(why, "assignment: job or worker id empty or longer than 255 bytes");
  Assignment m;
  m.job_id = in.job_id();
  m.patch_id = in.patch_id();
  m.worker_id = in.worker_id();
  m.attempt = in.attempt();
  if (!validate(m, why)) return false;
  *out = std::move(m);
  return true;
}

bool from_dds(const d::PatchResult& in, PatchResult* out, std::string* why) {
  if (!version_ok(in.protocol_version(), "result", why)) return false;
  if (!id_ok(in.job_id()) || !id_ok(in.worker_id()))
    return fail(why, "result: job or worker id empty or longer than 255 bytes");
  PatchResult m;
  m.protocol_version = in.protocol_version();
  m.job_id = in.job_id();
  m.patch_id = in.patch_id();
  m.worker_id = in.worker_id();
  m.attempt = in.attempt();
  m.ok = in.ok();
  m.error = in.error();
  m.gun_ids = in.gun_ids();
  unflat(in.distance_mm(), &m.distance_mm);
  unflat(in.time_s(), &m.time_s);
  m.sample_ids = in.sample_ids();
  unflat(in.weight(), &m.weight);
  m.pairs = in.pairs();
  m.iterations = in.iterations();
  m.objective = in.objective();
  m.kept_wls_round = in.kept_wls_round();
  m.visibility_s = in.visibility_s();
  m.solve_s = in.solve_s();
  m.total_s = in.total_s();
  if (m.attempt < 0) return fail(why, "result " + m.job_id + "/" + std::to_string(m.patch_id) + ": negative attempt");
  if (!validate(m, why)) return false;
  *out = std::move(m);
  return true;
}

bool from_dds(const d::WorkerStatus& in, WorkerStatus* out, std::string* why) {
  if (!version_ok(in.protocol_version(), "worker status", why)) return false;
  if (!id_ok(in.worker_id())) return fail(why, "worker status: worker id empty or longer than 255 bytes");
  const auto state = static_cast<std::uint32_t>(in.state());
  if (state > 2) return fail(why, "worker status " + in.worker_id() + ": unknown state " + std::to_string(state));
  WorkerStatus m;
  m.worker_id = in.worker_id();
  m.host = in.host();
  m.threads = in.threads();
  m.state = static_cast<WorkerState>(state);
  m.job_id = in.job_id();
  m.patch_id = in.patch_id();
  m.visibility = in.visibility();
  if (!validate(m, why)) return false;
  *out = std::move(m);
  return true;
}

bool validate(const JobStatus& m, std::string* why) {
  if (!id_ok(m.job_id)) return fail(why, "job status: job id empty or longer than 255 bytes");
  const auto s = static_cast<std::int32_t>(m.state);
  if (s < 0 || s > 3) return fail(why, "job status " + m.job_id + ": unknown state");
  if (m.patches_total < 0 || m.patches_done < 0 || m.patches_done > m.patches_total)
    return fail(why, "job status " + m.job_id + ": bad patch counts");
  return true;
}

bool from_dds(const d::JobStatus& in, JobStatus* out, std::string* why) {
  if (!version_ok(in.protocol_version(), "job status", why)) return false;
  const auto state = static_cast<std::uint32_t>(in.state());
  if (state > 3) return fail(why, "job status " + in.job_id() + ": unknown state " + std::to_string(state));
  if (in.patches_total() > 0x7fffffffu || in.patches_done() > 0x7fffffffu)
    return fail(why, "job status " + in.job_id() + ": bad patch counts");
  JobStatus m;
  m.job_id = in.job_id();
  m.state = static_cast<JobState>(state);
  m.phase = in.phase();
  m.patches_total = static_cast<std::int32_t>(in.patches_total());
  m.patches_done = static_cast<std::int32_t>(in.patches_done());
  m.objective = in.objective();
  m.message = in.message();
  m.data_released = in.data_released();
  if (!validate(m, why)) return false;
  *out = std::move(m);
  return true;
}

// ---------------------------------------------------------------------------------------------

void RejectLog::reject(const char* topic, const std::string& why) noexcept {
  ++count_;
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    if (last_log_ != std::chrono::steady_clock::time_point{} && now - last_log_ < std::chrono::seconds(1)) {
      ++unlogged_;
      return;
    }
    std::string more;
    if (unlogged_ > 0) more = " (and " + std::to_string(unlogged_) + " more dropped since the last line)";
    std::fprintf(stderr, "sprayplan %s: dropped an invalid %s sample: %s%s\n", who_.c_str(), topic, why.c_str(),
                 more.c_str());
    last_log_ = now;
    unlogged_ = 0;
  } catch (...) {
    // Logging is best effort; the sample is counted either way.
  }
}

}  // namespace sprayplan::dist
