#include "sprayplan/dist/protocol.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "sprayplan/error.h"
#include "sprayplan/options_json.h"

namespace sprayplan::dist {

namespace {

bool fail(std::string* why, const std::string& text) {
  if (why) *why = text;
  return false;
}

template <class M>
bool all_finite(const M& m) {
  return m.size() == 0 || m.allFinite();
}

bool ids_ok(const std::vector<Index>& ids, Index bound) {
  for (Index i : ids)
    if (i < 0 || (bound > 0 && i >= bound)) return false;
  return true;
}

}  // namespace

PlanOptions solve_options(const SolveSettings& s) {
  // A job's options are a few kB; anything near this is not one.
  constexpr std::size_t kMaxBytes = 1 << 20;
  if (s.options_json.size() > kMaxBytes) throw input_error("the options are larger than 1 MiB");
  // One object of scalars: anything nested deeper is refused while parsing, before a hostile
  // message's nesting can exhaust the stack when the value is destroyed.
  const nlohmann::ordered_json::parser_callback_t flat = [](int depth, nlohmann::json::parse_event_t event,
                                                            nlohmann::ordered_json&) {
    if (depth > 1 &&
        (event == nlohmann::json::parse_event_t::object_start || event == nlohmann::json::parse_event_t::array_start))
      throw input_error("the options nest objects or arrays");
    return true;
  };
  nlohmann::ordered_json j;
  try {
    j = nlohmann::ordered_json::parse(s.options_json, flat);
  } catch (const nlohmann::json::exception&) {
    throw input_error("the options are not valid JSON");
  }
  PlanOptions o;
  try {
    options_from_json(j, o, "the options");
  } catch (const Error& e) {
    throw input_error(e.what());
  }
  // The files name the coordinator's machine: the tables travel with the job, and a worker on
  // another PC has none of them (validate() would refuse a path it cannot read).
  o.deposition.profile_csv.clear();
  o.deposition.efficiency_csv.clear();
  o.mask.mesh_path.clear();
  o.keep_out.clear();
  std::string why;
  if (!o.validate(&why)) throw input_error(why);
  return o;
}

std::size_t payload_bytes(const JobDescription& m) {
  const SolveSettings& s = m.settings;
  return m.job_id.size() + 8 * static_cast<std::size_t>(m.workpiece.vertices.size()) +
         4 * static_cast<std::size_t>(m.workpiece.faces.size()) + s.options_json.size() +
         8 * (s.profile_h_per_sr.size() + s.efficiency_zeta.size()) + 16;
}

std::size_t payload_bytes(const PatchTask& m) {
  std::size_t b =
      m.job_id.size() + 4 * m.sample_ids.size() +
      8 * static_cast<std::size_t>(m.sample_position.size() + m.sample_normal.size() + m.target_mm.size() +
                                   m.background_mm.size() + m.start_distance_mm.size() + m.start_time_s.size()) +
      m.interior.size() + 32;
  for (const PatchTask::Level& l : m.levels)
    b += 4 * l.gun_ids.size() + 8 * static_cast<std::size_t>(l.base.size() + l.direction.size()) + l.on_strip.size() +
         8 * static_cast<std::size_t>(l.distance_lo_mm.size() + l.distance_hi_mm.size()) + 16;
  return b;
}

std::size_t payload_bytes(const PatchResult& m) {
  return m.job_id.size() + m.worker_id.size() + m.error.size() + 4 * (m.gun_ids.size() + m.sample_ids.size()) +
         8 * static_cast<std::size_t>(m.distance_mm.size() + m.time_s.size() + m.weight.size()) +
         4 * m.iterations.size() + 64;
}

bool validate(const JobDescription& m, std::string* why) {
  if (m.protocol_version != kProtocolVersion)
    return fail(why, "job: protocol version " + std::to_string(m.protocol_version) + ", expected " +
                         std::to_string(kProtocolVersion));
  if (m.job_id.empty()) return fail(why, "job: empty job id");
  const Mesh& w = m.workpiece;
  if (w.num_faces() == 0 || w.num_vertices() == 0) return fail(why, "job " + m.job_id + ": empty workpiece");
  if (!all_finite(w.vertices)) return fail(why, "job " + m.job_id + ": non-finite vertex coordinates");
  if (w.faces.minCoeff() < 0 || w.faces.maxCoeff() >= w.num_vertices())
    return fail(why, "job " + m.job_id + ": a face index is out of range");
  const SolveSettings& s = m.settings;
  std::string bad;
  try {
    const PlanOptions o = solve_options(s);
    if (o.solver == SolverKind::kNone) bad = "no solver";
    // What the worker builds: the model from the tables, the occlusion backend by name.
    if (o.visibility != "embree" && o.visibility != "egl") bad = "unknown visibility '" + o.visibility + "'";
  } catch (const Error& e) {
    bad = e.what();
  }
  if (!bad.empty()) return fail(why, "job " + m.job_id + ": bad settings: " + bad);
  if (s.profile_h_per_sr.size() < 256 || s.efficiency_zeta.size() != 91)
    return fail(why, "job " + m.job_id + ": deposition tables of the wrong size");
  for (double v : s.profile_h_per_sr)
    if (!(v >= 0) || !std::isfinite(v)) return fail(why, "job " + m.job_id + ": bad profile value");
  for (double v : s.efficiency_zeta)
    if (!(v >= 0 && v <= 1)) return fail(why, "job " + m.job_id + ": bad efficiency value");
  if (m.patches < 1) return fail(why, "job " + m.job_id + ": no patches");
  return true;
}

bool validate(const PatchTask& m, std::string* why, Index sample_count) {
  const std::string at = "task " + m.job_id + "/" + std::to_string(m.patch_id);
  if (m.protocol_version != kProtocolVersion)
    return fail(why, at + ": protocol version " + std::to_string(m.protocol_version));
  if (m.job_id.empty() || m.patch_id < 0) return fail(why, at + ": empty job id or negative patch id");
  const Index ns = static_cast<Index>(m.sample_ids.size());
  if (m.sample_position.rows() != ns || m.sample_normal.rows() != ns || m.target_mm.size() != ns ||
      m.background_mm.size() != ns || static_cast<Index>(m.interior.size()) != ns)
    return fail(why, at + ": sample arrays of different lengths");
  if (m.owned_samples < 0 || m.owned_samples > ns) return fail(why, at + ": owned sample count out of range");
  if (!ids_ok(m.sample_ids, sample_count)) return fail(why, at + ": a sample id is out of range");
  if (!all_finite(m.sample_position) || !all_finite(m.sample_normal) || !all_finite(m.target_mm) ||
      !all_finite(m.background_mm))
    return fail(why, at + ": non-finite sample data");
  if (ns > 0 && (m.target_mm.minCoeff() <= 0 || m.background_mm.minCoeff() < 0))
    return fail(why, at + ": targets must be > 0 and backgrounds >= 0");
  if (m.levels.empty()) return fail(why, at + ": no gun levels");
  for (size_t l = 0; l < m.levels.size(); ++l) {
    const PatchTask::Level& g = m.levels[l];
    const Index n = static_cast<Index>(g.gun_ids.size());
    if (g.base.rows() != n || g.direction.rows() != n || static_cast<Index>(g.on_strip.size()) != n)
      return fail(why, at + ": gun arrays of level " + std::to_string(l) + " of different lengths");
    if (g.owned_guns < 0 || g.owned_guns > n) return fail(why, at + ": owned gun count out of range");
    if (!ids_ok(g.gun_ids, 0) || !all_finite(g.base) || !all_finite(g.direction) || !(g.spacing_mm > 0))
      return fail(why, at + ": bad gun data on level " + std::to_string(l));
    for (Index j = 0; j < n; ++j)
      if (std::abs(g.direction.row(j).norm() - 1) > 1e-6)
        return fail(why, at + ": a gun direction is not a unit vector");
    if (g.distance_lo_mm.size() != n || g.distance_hi_mm.size() != n)
      return fail(why, at + ": distance intervals of level " + std::to_string(l) + " do not match its guns");
    for (Index j = 0; j < n; ++j)
      if (!(g.distance_lo_mm[j] <= g.distance_hi_mm[j]) || !std::isfinite(g.distance_hi_mm[j]) ||
          g.distance_lo_mm[j] <= 0)
        return fail(why, at + ": an empty or non-finite distance interval on level " + std::to_string(l));
  }
  const Index n0 = static_cast<Index>(m.levels[0].gun_ids.size());
  if (m.start_distance_mm.size() != m.start_time_s.size() ||
      (m.start_distance_mm.size() != 0 && m.start_distance_mm.size() != n0))
    return fail(why, at + ": the start values do not match the first level's guns");
  if (!all_finite(m.start_distance_mm) || !all_finite(m.start_time_s) || !(m.start_scale > 0) ||
      !std::isfinite(m.start_scale) || (m.start_time_s.size() && m.start_time_s.minCoeff() < 0))
    return fail(why, at + ": bad start values");
  return true;
}

bool validate(const PatchResult& m, std::string* why, Index gun_count, Index sample_count) {
  const std::string at = "result " + m.job_id + "/" + std::to_string(m.patch_id);
  if (m.protocol_version != kProtocolVersion)
    return fail(why, at + ": protocol version " + std::to_string(m.protocol_version));
  if (m.job_id.empty() || m.patch_id < 0 || m.worker_id.empty())
    return fail(why, at + ": missing job, patch or worker id");
  if (!m.ok) return true;  // a failure report carries no arrays
  if (static_cast<size_t>(m.distance_mm.size()) != m.gun_ids.size() ||
      static_cast<size_t>(m.time_s.size()) != m.gun_ids.size())
    return fail(why, at + ": gun arrays of different lengths");
  if (static_cast<size_t>(m.weight.size()) != m.sample_ids.size())
    return fail(why, at + ": sample arrays of different lengths");
  if (!ids_ok(m.gun_ids, gun_count) || !ids_ok(m.sample_ids, sample_count))
    return fail(why, at + ": an id is out of range");
  if (!all_finite(m.distance_mm) || !all_finite(m.time_s) || !all_finite(m.weight))
    return fail(why, at + ": non-finite values");
  if ((m.time_s.size() && m.time_s.minCoeff() < 0) || (m.distance_mm.size() && m.distance_mm.minCoeff() < 0) ||
      (m.weight.size() && m.weight.minCoeff() < 0))
    return fail(why, at + ": negative times, distances or weights");
  return true;
}

bool validate(const Assignment& m, std::string* why) {
  if (m.job_id.empty() || m.worker_id.empty() || m.patch_id < 0 || m.attempt < 0)
    return fail(why, "assignment: missing job or worker id, or a negative patch or attempt");
  return true;
}

bool validate(const WorkerStatus& m, std::string* why) {
  if (m.worker_id.empty()) return fail(why, "worker status: empty worker id");
  if (m.threads < 0 || m.threads > 4096) return fail(why, "worker status " + m.worker_id + ": bad thread count");
  const auto s = static_cast<std::int32_t>(m.state);
  if (s < 0 || s > 2) return fail(why, "worker status " + m.worker_id + ": unknown state");
  return true;
}

}  // namespace sprayplan::dist
