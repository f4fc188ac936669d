#include "job_journal.h"

#include <fastdds/rtps/common/SerializedPayload.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dds_convert.h"
#include "sprayplan/atomic_file.h"
#include "sprayplan/error.h"
#include "sprayplanPubSubTypes.h"

namespace sprayplan::dist {

namespace fs = std::filesystem;
using nlohmann::json;

bool valid_service_job_id(const std::string& id, std::string* why) {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (id.empty() || id.size() > 200) return fail("the job id must be 1 to 200 characters long");
  if (id[0] == '.') return fail("the job id must not start with '.'");
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-'))
      return fail("the job id may hold only letters, digits, '.', '_' and '-'");
  return true;
}

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_whole(const fs::path& p, const std::string& bytes) {
  AtomicFile f(p.string());
  f.write(bytes);
  f.commit();
}

ServiceState state_from(const std::string& s) {
  for (ServiceState k : {ServiceState::kQueued, ServiceState::kRunning, ServiceState::kSucceeded, ServiceState::kFailed,
                         ServiceState::kCancelled})
    if (s == service_state_name(k)) return k;
  throw input_error("journal: unknown state '" + s + "'");
}

// The mesh bit for bit: counts, then the raw doubles and ints.
std::string mesh_bytes(const Mesh& m) {
  std::string out = "sprayplan-mesh-1\n";
  const std::int64_t nv = m.vertices.rows(), nf = m.faces.rows(), nt = m.vertex_target_mm.size();
  out.append(reinterpret_cast<const char*>(&nv), 8);
  out.append(reinterpret_cast<const char*>(&nf), 8);
  out.append(reinterpret_cast<const char*>(&nt), 8);
  for (Index i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) {
      const double x = m.vertices(i, k);
      out.append(reinterpret_cast<const char*>(&x), 8);
    }
  for (Index i = 0; i < nf; ++i)
    for (int k = 0; k < 3; ++k) {
      const std::int32_t x = m.faces(i, k);
      out.append(reinterpret_cast<const char*>(&x), 4);
    }
  out.append(reinterpret_cast<const char*>(m.vertex_target_mm.data()), static_cast<size_t>(nt) * 8);
  return out;
}

bool mesh_from(const std::string& b, Mesh* m) {
  const std::string magic = "sprayplan-mesh-1\n";
  if (b.compare(0, magic.size(), magic) != 0 || b.size() < magic.size() + 24) return false;
  std::int64_t nv, nf, nt;
  const char* p = b.data() + magic.size();
  std::memcpy(&nv, p, 8);
  std::memcpy(&nf, p + 8, 8);
  std::memcpy(&nt, p + 16, 8);
  if (nv < 0 || nf < 0 || nt < 0 || nv > (1 << 28) || nf > (1 << 28) || nt > nv) return false;
  if (b.size() !=
      magic.size() + 24 + static_cast<size_t>(nv) * 24 + static_cast<size_t>(nf) * 12 + static_cast<size_t>(nt) * 8)
    return false;
  p += 24;
  m->vertices.resize(nv, 3);
  m->faces.resize(nf, 3);
  for (Index i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k, p += 8) std::memcpy(&m->vertices(i, k), p, 8);
  for (Index i = 0; i < nf; ++i)
    for (int k = 0; k < 3; ++k, p += 4) std::memcpy(&m->faces(i, k), p, 4);
  m->vertex_target_mm.resize(nt);
  // An empty target has no data pointer, and memcpy from or to null is undefined even for 0 bytes.
  if (nt > 0) std::memcpy(m->vertex_target_mm.data(), p, static_cast<size_t>(nt) * 8);
  return true;
}

}  // namespace

std::string serialize(const PatchResult& r) {
  sprayplan::dds::PatchResult s = to_dds(r);
  sprayplan::dds::PatchResultPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&s)());
  if (!type.serialize(&s, &payload)) throw environment_error("journal: cannot serialise a patch result");
  return std::string(reinterpret_cast<const char*>(payload.data), payload.length);
}

bool deserialize(const std::string& bytes, PatchResult* r, std::string* why) {
  sprayplan::dds::PatchResultPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
  std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<std::uint32_t>(bytes.size());
  sprayplan::dds::PatchResult s;
  try {
    if (!type.deserialize(&payload, &s)) {
      *why = "not a patch result";
      return false;
    }
  } catch (const std::exception& e) {
    *why = std::string("not a patch result: ") + e.what();
    return false;
  }
  return from_dds(s, r, why);
}

JobJournal::JobJournal(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(fs::path(dir_) / "jobs", ec);
  if (ec) throw environment_error("cannot create the state directory " + dir_ + "/jobs: " + ec.message());
}

std::string JobJournal::job_dir(const std::string& id) const { return (fs::path(dir_) / "jobs" / id).string(); }

bool JobJournal::exists(const std::string& id) const { return fs::exists(fs::path(job_dir(id)) / "state.json"); }

void JobJournal::accept(const JobRequest& r, std::int64_t seq) {
  const fs::path d = job_dir(r.job_id);
  std::error_code ec;
  fs::create_directories(d / "patches", ec);
  if (ec) throw environment_error("cannot create " + d.string() + ": " + ec.message());
  write_whole(d / "workpiece.bin", mesh_bytes(r.workpiece));
  write_whole(
      d / "request.json",
      json{{"job_id", r.job_id}, {"seq", seq}, {"client", r.client}, {"options_json", r.options_json}}.dump(1) + "\n");
  // Last: a job counts as accepted once its state file is there.
  set_state(r.job_id, ServiceState::kQueued, "");
}

void JobJournal::set_state(const std::string& id, ServiceState s, const std::string& message) {
  write_whole(fs::path(job_dir(id)) / "state.json",
              json{{"state", service_state_name(s)}, {"message", message}}.dump() + "\n");
}

void JobJournal::add_patch(const std::string& id, const PatchResult& r) {
  write_whole(fs::path(job_dir(id)) / "patches" / (std::to_string(r.patch_id) + ".cdr"), serialize(r));
}

std::map<int, PatchResult> JobJournal::patches(const std::string& id) const {
  std::map<int, PatchResult> out;
  const fs::path d = fs::path(job_dir(id)) / "patches";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(d, ec)) {
    if (e.path().extension() != ".cdr") continue;
    PatchResult r;
    std::string why;
    if (!deserialize(slurp(e.path()), &r, &why)) {
      std::fprintf(stderr, "sprayplan: warning: journal: %s skipped: %s\n", e.path().c_str(), why.c_str());
      continue;
    }
    out[r.patch_id] = std::move(r);
  }
  return out;
}

std::vector<JournalEntry> JobJournal::load() const {
  std::vector<JournalEntry> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(dir_) / "jobs", ec)) {
    const fs::path& d = e.path();
    if (!fs::exists(d / "state.json")) continue;  // killed before the acceptance was complete
    try {
      JournalEntry j;
      const json req = json::parse(slurp(d / "request.json"));
      const json st = json::parse(slurp(d / "state.json"));
      j.request.job_id = req.at("job_id").get<std::string>();
      j.request.client = req.at("client").get<std::string>();
      j.request.options_json = req.at("options_json").get<std::string>();
      j.seq = req.at("seq").get<std::int64_t>();
      j.state = state_from(st.at("state").get<std::string>());
      j.message = st.at("message").get<std::string>();
      if (!mesh_from(slurp(d / "workpiece.bin"), &j.request.workpiece)) throw input_error("workpiece.bin is damaged");
      out.push_back(std::move(j));
    } catch (const std::exception& x) {
      std::fprintf(stderr, "sprayplan: warning: journal: %s skipped: %s\n", d.c_str(), x.what());
    }
  }
  std::sort(out.begin(), out.end(), [](const JournalEntry& a, const JournalEntry& b) { return a.seq < b.seq; });
  return out;
}

}  // namespace sprayplan::dist
