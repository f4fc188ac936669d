// load_mesh: finding the reader, assimp, and the processing every reader's output goes through.

#include "sprayplan/mesh_io.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <assimp/DefaultLogger.hpp>
#include <assimp/Importer.hpp>
#include <assimp/LogStream.hpp>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <numeric>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "mesh_io_internal.h"
#include "sprayplan/atomic_file.h"
#include "sprayplan/error.h"

namespace sprayplan {
namespace io {

std::string format_double(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string quote_token(std::string_view token) {
  constexpr std::size_t kMax = 40;
  std::string s;
  for (const char c : token.substr(0, kMax))
    s += (static_cast<unsigned char>(c) < ' ' || static_cast<unsigned char>(c) >= 127) ? '?' : c;
  if (token.size() > kMax) s += "...";
  return s;
}

void write_file(const std::string& path, const std::string& bytes) {
  // A half-written mesh is worse than none, and one that replaced a good file worse still.
  AtomicFile out(path);
  out.write(bytes);
  out.commit();
}

namespace {

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// Opens and reads the whole file, so that every "cannot open" case gets our own message rather
// than whatever the reader behind would say.
std::string read_file(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) {
    if (ec && ec != std::errc::no_such_file_or_directory) throw ReadFailure(ec.message());
    throw ReadFailure("no such file");
  }
  if (std::filesystem::is_directory(status)) throw ReadFailure("it is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ReadFailure(std::string("cannot open it: ") + std::strerror(errno));
  std::string data;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size > 0) {
    data.resize(static_cast<std::size_t>(size));
    in.seekg(0, std::ios::beg);
    in.read(data.data(), size);
    if (in.gcount() != size) throw ReadFailure(std::string("cannot read it: ") + std::strerror(errno));
  } else {
    // Not seekable (a pipe, /dev/stdin): read as a stream.
    in.clear();
    in.seekg(0, std::ios::beg);
    std::ostringstream s;
    s << in.rdbuf();
    data = s.str();
  }
  if (data.empty()) throw ReadFailure("file is empty");
  return data;
}

bool starts_with_ply_magic(std::string_view d) {
  return d.size() >= 4 && d.substr(0, 3) == "ply" && (d[3] == '\n' || d[3] == '\r');
}

// assimp 5.2.5 takes an STL as binary only when its size is exactly 84 + 50·N, and otherwise as
// ASCII when it starts with "solid": a truncated binary STL whose header starts with "solid"
// would be parsed as text (its 7-bit check never fires: `char > 127` on a signed char). So
// decide here and say what is wrong with a binary STL that does not add up.
void check_stl(std::string_view d) {
  bool text = true;
  for (const char c : d.substr(0, 4096)) {
    const auto u = static_cast<unsigned char>(c);
    // Bytes from 128 up may be UTF-8 in a solid's name; floats and the attribute counts of a
    // binary STL put NULs and other control bytes into any 4 KiB.
    if (u == 127 || (u < ' ' && c != '\n' && c != '\r' && c != '\t' && c != '\f' && c != '\v')) {
      text = false;
      break;
    }
  }
  std::size_t i = 0;
  while (i < d.size() && std::isspace(static_cast<unsigned char>(d[i]))) ++i;
  const bool solid = d.substr(i, 5) == "solid";
  if (d.size() < 84) {
    if (solid && text) return;
    throw ReadFailure("not an STL file: " + std::to_string(d.size()) +
                      " bytes are too few for a binary STL (at least 84) and it is not an ASCII STL");
  }
  std::uint32_t count = 0;
  std::memcpy(&count, d.data() + 80, 4);
  if constexpr (std::endian::native == std::endian::big) {
    count = (count >> 24) | ((count >> 8) & 0xff00u) | ((count << 8) & 0xff0000u) | (count << 24);
  }
  const std::uint64_t expected = 84 + 50 * static_cast<std::uint64_t>(count);
  if (expected == d.size()) return;  // binary, and assimp agrees
  if (solid && text) return;         // ASCII
  if (text) throw ReadFailure("not an STL file: it is text but does not start with 'solid'");
  if (d.size() < expected) {
    throw ReadFailure("file is truncated (expected " + std::to_string(count) + " triangles, found " +
                      std::to_string((d.size() - 84) / 50) + ")");
  }
  throw ReadFailure("not a valid binary STL: its header says " + std::to_string(count) + " triangles (" +
                    std::to_string(expected) + " bytes) but the file has " + std::to_string(d.size()) + " bytes");
}

// assimp picks a glTF reader by content and, when that says no, tries its other readers on
// the bytes: random bytes named .glb end up in the OBJ reader ("OBJ: Invalid face index").
void check_gltf(std::string_view d, const std::string& ext) {
  if (ext == "glb") {
    if (d.substr(0, 4) != "glTF") throw ReadFailure("not a GLB file: it does not start with 'glTF'");
    return;
  }
  std::size_t i = d.substr(0, 3) == "\xEF\xBB\xBF" ? 3 : 0;  // a UTF-8 byte order mark
  while (i < d.size() && std::isspace(static_cast<unsigned char>(d[i]))) ++i;
  if (i >= d.size() || d[i] != '{') throw ReadFailure("not a glTF file: it is not a JSON object");
}

// Collects assimp's warnings and errors while one file is read: some of its readers report
// problems such as a missing "endsolid" only there and carry on.
class CaptureStream : public Assimp::LogStream {
 public:
  explicit CaptureStream(std::vector<std::string>* lines) : lines_(lines) {}
  void write(const char* message) override {
    std::string m(message);
    while (!m.empty() && (m.back() == '\n' || m.back() == '\r')) m.pop_back();
    // Drop the "Warn,  T0: " prefix.
    if (const auto colon = m.find(": "); colon < 16) m.erase(0, colon + 2);  // npos is not < 16
    if (lines_->size() < 5 && std::find(lines_->begin(), lines_->end(), m) == lines_->end()) lines_->push_back(m);
  }

 private:
  std::vector<std::string>* lines_;
};

std::mutex& assimp_logger_mutex() {
  static std::mutex m;
  return m;
}

constexpr unsigned kAssimpSteps = aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_PreTransformVertices |
                                  aiProcess_DropNormals | aiProcess_ValidateDataStructure;

// Reads with assimp and concatenates the triangles of all meshes (node transforms applied).
// Points and lines are ignored. `log`, when given, receives assimp's warnings and errors.
RawMesh read_assimp(const std::string& path, std::vector<std::string>* log) {
  Assimp::Importer importer;
  const aiScene* scene = nullptr;
  {
    // The logger is a process-wide singleton: one capture at a time.
    std::lock_guard lock(assimp_logger_mutex());
    std::vector<std::string> lines;
    struct LoggerScope {
      explicit LoggerScope(std::vector<std::string>* sink) {
        Assimp::DefaultLogger::create("", Assimp::Logger::NORMAL, 0);
        // The logger owns and deletes the stream.
        Assimp::DefaultLogger::get()->attachStream(new CaptureStream(sink), Assimp::Logger::Warn | Assimp::Logger::Err);
      }
      ~LoggerScope() { Assimp::DefaultLogger::kill(); }
      LoggerScope(const LoggerScope&) = delete;
      LoggerScope& operator=(const LoggerScope&) = delete;
    } logger(&lines);
    // Post-processing only once the scene has meshes: on an empty one the validation step
    // fails with "aiScene::mNumMeshes is 0", which says less than "no triangles".
    scene = importer.ReadFile(path, 0);
    std::size_t faces = 0;
    for (unsigned m = 0; scene && m < scene->mNumMeshes; ++m) faces += scene->mMeshes[m]->mNumFaces;
    if (faces > 0) scene = importer.ApplyPostProcessing(kAssimpSteps);
    if (log) *log = lines;
  }
  if (!scene) {
    std::string why = importer.GetErrorString();
    std::replace(why.begin(), why.end(), '\n', ' ');
    while (!why.empty() && why.back() == ' ') why.pop_back();
    throw ReadFailure("assimp: " + (why.empty() ? std::string("unknown error") : why));
  }
  RawMesh raw;
  raw.file_vertex_numbers = false;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) || !mesh->mVertices) continue;
    const std::size_t base = raw.xyz.size() / 3;
    if (base + mesh->mNumVertices > static_cast<std::size_t>(std::numeric_limits<Index>::max()))
      throw ReadFailure("too many vertices");
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      raw.xyz.insert(raw.xyz.end(), {static_cast<double>(p.x), static_cast<double>(p.y), static_cast<double>(p.z)});
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // a point or line left in a mixed mesh
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= mesh->mNumVertices) throw ReadFailure("assimp returned an out-of-range vertex index");
        raw.triangles.push_back(static_cast<Index>(base + face.mIndices[k]));
      }
    }
  }
  return raw;
}

std::string point_text(const double* p) {
  return "(" + format_double(p[0]) + ", " + format_double(p[1]) + ", " + format_double(p[2]) + ")";
}

std::string count_text(std::size_t n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, std::abs(v) >= 100 && std::abs(v) < 1e7 ? "%.0f" : "%.3g", v);
  return buf;
}

// Meshes are read as mm (SPEC §1), and files in other units are common: CAD and glTF export
// metres, older tools inches. A part under kSmallPartMm across is smaller than one spray
// footprint (2R ≈ 32 mm at the defaults) and far more likely in another unit, so the warning
// names each unit that would make it a part of plausible size (kPlausibleMm), metres first as
// the most common; above kLargePartMm (100 m) no coating cell fits it.
std::string unit_warning(double extent_mm, const std::string& format) {
  constexpr double kSmallPartMm = 20, kLargePartMm = 1e5;
  constexpr double kPlausibleMm[2] = {20, 5e4};
  if (extent_mm > kLargePartMm) {
    return "the part is " + short_number(extent_mm) + " mm (" + short_number(extent_mm / 1000) +
           " m) across, larger than any coating cell: the mesh looks like it is not in mm; use --unit-scale";
  }
  if (!(extent_mm < kSmallPartMm)) return {};
  struct Unit {
    const char *option, *name;
    double factor;
  };
  std::string options;
  for (const Unit u : {Unit{"m", "metres", 1000}, Unit{"in", "inches", 25.4}, Unit{"cm", "cm", 10}}) {
    const double e = extent_mm * u.factor;
    if (e < kPlausibleMm[0] || e > kPlausibleMm[1]) continue;
    options += std::string(options.empty() ? "if it is in " : ", in ") + u.name + " use --units " + u.option + " (" +
               short_number(e) + " mm)";
  }
  std::string w = "the part is only " + short_number(extent_mm) + " mm across: the file is probably not in mm; " +
                  (options.empty() ? "check its units (--units, --unit-scale)" : options);
  if (format == "gltf" || format == "glb") w += " (glTF is in metres by convention)";
  return w;
}

// A vertex far outside the bulk of the others is the signature of a corrupt coordinate (a flipped
// exponent bit). Left in, it would make every other triangle "degenerate" against the part's
// size and be dropped, and its own triangles slivers metres long that face each other, which
// the planner would sample and see with billions of pairs. The bulk is the box of the
// 0.5–99.5 % quantiles of each coordinate over the referenced vertices; "far" is farther from
// it than kOutlierFactor times its largest extent. Meshes of fewer than kOutlierMinVertices
// vertices have no meaningful quantiles and are not judged.
constexpr double kOutlierFactor = 10;
constexpr std::size_t kOutlierMinVertices = 200;

void check_outliers(const RawMesh& raw) {
  const std::size_t nv = raw.xyz.size() / 3;
  std::vector<char> used(nv, 0);
  for (const Index i : raw.triangles) used[static_cast<std::size_t>(i)] = 1;
  std::vector<std::size_t> ids;
  for (std::size_t v = 0; v < nv; ++v)
    if (used[v]) ids.push_back(v);
  if (ids.size() < kOutlierMinVertices) return;
  Eigen::Vector3d lo, hi;
  std::vector<double> c(ids.size());
  for (int k = 0; k < 3; ++k) {
    for (std::size_t i = 0; i < ids.size(); ++i) c[i] = raw.xyz[3 * ids[i] + static_cast<std::size_t>(k)];
    const auto at = [&](double q) {
      const auto it = c.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(c.size() - 1));
      std::nth_element(c.begin(), it, c.end());
      return *it;
    };
    lo[k] = at(0.005);
    hi[k] = at(0.995);
  }
  const Eigen::AlignedBox3d bulk(lo, hi);
  const double size = bulk.sizes().maxCoeff();
  if (!(size > 0)) return;
  for (const std::size_t v : ids) {
    const double* p = &raw.xyz[3 * v];
    const double out = bulk.exteriorDistance(Eigen::Vector3d(p[0], p[1], p[2]));
    if (out <= kOutlierFactor * size) continue;
    std::string what = "vertex " + std::to_string(v) + " (numbered from 0)";
    if (!raw.file_vertex_numbers) {  // assimp renumbered: name a triangle instead
      const auto t =
          std::find(raw.triangles.begin(), raw.triangles.end(), static_cast<Index>(v)) - raw.triangles.begin();
      what = "a corner of triangle " + std::to_string(t / 3) + " (numbered from 0)";
    }
    throw ReadFailure(what + " at " + point_text(p) + " lies " + short_number(out) +
                      " units outside the rest of the part, which is " + short_number(size) +
                      " across: a corrupt coordinate?");
  }
}

// Everything after reading: checks, welding, dropping, scaling, flipping, topology counts.
Mesh process(RawMesh& raw, const MeshLoadOptions& options, MeshLoadReport& report) {
  const std::size_t nv = raw.xyz.size() / 3;
  const std::size_t nt = raw.triangles.size() / 3;
  report.input_vertices = static_cast<Index>(nv);
  report.input_triangles = static_cast<Index>(nt);
  if (nt == 0) {
    // The vertex count helps only where it is the file's (assimp leaves out point meshes).
    if (!raw.file_vertex_numbers) throw ReadFailure("it contains no triangles");
    throw ReadFailure("it contains no triangles (" + count_text(nv, "vertex", "vertices") +
                      (raw.short_faces ? ", " + count_text(static_cast<std::size_t>(raw.short_faces), "face", "faces") +
                                             " of fewer than three corners"
                                       : std::string()) +
                      ")");
  }

  // Non-finite values make the welding sort meaningless: refuse them first.
  for (std::size_t v = 0; v < nv; ++v) {
    const double* p = &raw.xyz[3 * v];
    if (std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2])) continue;
    if (raw.file_vertex_numbers) {
      throw ReadFailure("vertex " + std::to_string(v) + " (numbered from 0) has a non-finite coordinate " +
                        point_text(p));
    }
    std::size_t t = 0;
    while (t < nt && raw.triangles[3 * t] != static_cast<Index>(v) &&
           raw.triangles[3 * t + 1] != static_cast<Index>(v) && raw.triangles[3 * t + 2] != static_cast<Index>(v))
      ++t;
    if (t < nt) {
      throw ReadFailure("a corner of triangle " + std::to_string(t) +
                        " (numbered from 0) has a non-finite coordinate " + point_text(p));
    }
    throw ReadFailure("a vertex has a non-finite coordinate " + point_text(p));
  }
  const bool has_target = !raw.target_mm.empty();
  for (std::size_t v = 0; v < raw.target_mm.size(); ++v) {
    if (!(std::isfinite(raw.target_mm[v]) && raw.target_mm[v] > 0)) {
      throw ReadFailure("vertex " + std::to_string(v) + " has target_mm " + format_double(raw.target_mm[v]) +
                        "; a target thickness must be a finite number > 0");
    }
  }
  for (std::size_t v = 0; v < raw.mask.size(); ++v)
    if (!(raw.mask[v] >= 0 && raw.mask[v] <= 1))
      throw ReadFailure("vertex " + std::to_string(v) + " has mask " + format_double(raw.mask[v]) +
                        "; a mask is 1 (bare) or 0 (coated)");
  for (const Index i : raw.triangles) {
    if (i < 0 || static_cast<std::size_t>(i) >= nv)
      throw ReadFailure("a triangle refers to vertex " + std::to_string(i) + ", which does not exist");
  }
  check_outliers(raw);

  // Weld: sort by position (ties by index), so each run of equal positions is one vertex; the
  // run's first index in file order is the one kept, and kept vertices stay in file order.
  // Comparing doubles makes -0 and +0 equal, as they are as positions.
  std::vector<Index> order(nv);
  std::iota(order.begin(), order.end(), Index{0});
  const double* xyz = raw.xyz.data();
  std::sort(order.begin(), order.end(), [xyz](Index a, Index b) {
    const double* p = xyz + 3 * static_cast<std::size_t>(a);
    const double* q = xyz + 3 * static_cast<std::size_t>(b);
    if (p[0] != q[0]) return p[0] < q[0];
    if (p[1] != q[1]) return p[1] < q[1];
    if (p[2] != q[2]) return p[2] < q[2];
    return a < b;
  });
  std::vector<Index> canonical(nv);
  for (std::size_t i = 0; i < nv;) {
    std::size_t j = i + 1;
    const double* p = xyz + 3 * static_cast<std::size_t>(order[i]);
    while (j < nv) {
      const double* q = xyz + 3 * static_cast<std::size_t>(order[j]);
      if (p[0] != q[0] || p[1] != q[1] || p[2] != q[2]) break;
      ++j;
    }
    for (std::size_t k = i; k < j; ++k) canonical[static_cast<std::size_t>(order[k])] = order[i];
    i = j;
  }
  std::vector<Index> welded_id(nv, -1);  // file vertex -> welded vertex
  Index n_welded = 0;
  for (std::size_t v = 0; v < nv; ++v) {
    if (canonical[v] == static_cast<Index>(v)) welded_id[v] = n_welded++;
  }
  for (std::size_t v = 0; v < nv; ++v) welded_id[v] = welded_id[static_cast<std::size_t>(canonical[v])];
  report.welded_vertices = static_cast<Index>(nv) - n_welded;

  // Degenerate triangles: a repeated index after welding, or an area that is zero against the
  // part's size (kDegenerateAreaFraction · diagonal², diagonal of the triangles' corners).
  Eigen::AlignedBox3d box;
  for (const Index i : raw.triangles) box.extend(Eigen::Vector3d(xyz + 3 * static_cast<std::size_t>(i)));
  const double min_double_area = 2 * kDegenerateAreaFraction * box.diagonal().squaredNorm();
  std::vector<std::array<Index, 3>> kept;
  kept.reserve(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const std::array<Index, 3> f = {raw.triangles[3 * t], raw.triangles[3 * t + 1], raw.triangles[3 * t + 2]};
    const std::array<Index, 3> w = {welded_id[static_cast<std::size_t>(f[0])],
                                    welded_id[static_cast<std::size_t>(f[1])],
                                    welded_id[static_cast<std::size_t>(f[2])]};
    if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) continue;
    const Eigen::Vector3d a(xyz + 3 * static_cast<std::size_t>(f[0]));
    const Eigen::Vector3d b(xyz + 3 * static_cast<std::size_t>(f[1]));
    const Eigen::Vector3d c(xyz + 3 * static_cast<std::size_t>(f[2]));
    if ((b - a).cross(c - a).norm() <= min_double_area) continue;
    kept.push_back(w);
  }
  report.dropped_degenerate = static_cast<Index>(nt - kept.size()) + raw.short_faces;
  if (kept.empty())
    throw ReadFailure("all " + count_text(nt, "triangle is", "triangles are") + " degenerate (zero area)");

  // Drop vertices no kept triangle uses, keeping the order of the rest.
  std::vector<Index> final_id(static_cast<std::size_t>(n_welded), -1);
  for (const auto& f : kept)
    for (const Index w : f) final_id[static_cast<std::size_t>(w)] = 0;
  Index n_final = 0;
  for (auto& id : final_id)
    if (id == 0) id = n_final++;
  report.dropped_unreferenced = n_welded - n_final;

  Mesh mesh;
  mesh.vertices.resize(n_final, 3);
  if (has_target) mesh.vertex_target_mm = Eigen::VectorXd::Zero(n_final);
  Eigen::VectorXd merged = Eigen::VectorXd::Zero(has_target ? n_final : 0);
  for (std::size_t v = 0; v < nv; ++v) {
    const Index id = final_id[static_cast<std::size_t>(welded_id[v])];
    if (id < 0) continue;
    if (canonical[v] == static_cast<Index>(v)) mesh.vertices.row(id) << xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2];
    if (has_target) {
      mesh.vertex_target_mm[id] += raw.target_mm[v];
      merged[id] += 1;
    }
  }
  if (has_target) mesh.vertex_target_mm.array() /= merged.array();
  if (!raw.mask.empty()) {
    // A welded vertex is bare when any of its copies is: a mask errs towards bare.
    mesh.vertex_mask = Eigen::VectorXd::Zero(n_final);
    for (std::size_t v = 0; v < nv; ++v) {
      const Index id = final_id[static_cast<std::size_t>(welded_id[v])];
      if (id >= 0) mesh.vertex_mask[id] = std::max(mesh.vertex_mask[id], raw.mask[v]);
    }
  }
  mesh.faces.resize(static_cast<Index>(kept.size()), 3);
  for (std::size_t t = 0; t < kept.size(); ++t) {
    for (int k = 0; k < 3; ++k) mesh.faces(static_cast<Index>(t), k) = final_id[static_cast<std::size_t>(kept[t][k])];
  }

  if (options.unit_scale != 1.0) scale(mesh, options.unit_scale);
  if (!mesh.vertices.allFinite())
    throw ReadFailure("a coordinate overflows to infinity when multiplied by the unit scale " +
                      format_double(options.unit_scale));
  if (options.flip) flip_orientation(mesh);

  const MeshTopology topo = build_topology(mesh);
  report.non_manifold_edges = topo.non_manifold_edges;
  report.boundary_edges = static_cast<Index>(topo.boundary_edges.size());
  report.boundary_loops = static_cast<Index>(topo.boundary_loops.size());
  report.inconsistently_oriented_edges = topo.inconsistently_oriented_edges;
  report.bounds_mm = bounding_box(mesh);
  report.has_target = mesh.has_target();

  if (topo.non_manifold_edges > 0) {
    report.warnings.push_back(count_text(static_cast<std::size_t>(topo.non_manifold_edges), "edge is", "edges are") +
                              " non-manifold (more than two triangles meet there); surface walks treat them as walls");
  }
  if (topo.inconsistently_oriented_edges > 0) {
    report.warnings.push_back(
        count_text(static_cast<std::size_t>(topo.inconsistently_oriented_edges), "edge joins", "edges join") +
        " triangles of opposite winding: the coated side is not consistent across the mesh");
  }
  if (const std::string w = unit_warning(report.bounds_mm.sizes().maxCoeff(), report.format); !w.empty())
    report.warnings.push_back(w);
  for (const auto& line : raw.warnings) report.warnings.push_back(line);
  return mesh;
}

}  // namespace
}  // namespace io

bool MeshLoadOptions::validate(std::string* error) const {
  if (!(std::isfinite(unit_scale) && unit_scale > 0)) {
    if (error) *error = "unit_scale must be a finite number > 0, not " + io::format_double(unit_scale);
    return false;
  }
  return true;
}

Mesh load_mesh(const std::string& path, const MeshLoadOptions& options, MeshLoadReport* report) {
  std::string why;
  if (!options.validate(&why)) throw usage_error("cannot load workpiece '" + path + "': " + why);
  MeshLoadReport local;
  MeshLoadReport& r = report ? *report : local;
  r = MeshLoadReport{};
  try {
    const std::string ext = io::lower_extension(path);
    io::RawMesh raw;
    {
      // Our readers work on the whole file; for assimp, reading it first checks that it exists,
      // is readable and not empty, and lets us look at its bytes.
      const std::string data = io::read_file(path);
      if (io::starts_with_ply_magic(data)) {
        r.format = "ply";
        raw = io::read_ply(data);
      } else if (ext == "ply") {
        throw io::ReadFailure("not a PLY file: it does not start with 'ply'");
      } else if (ext == "off" || io::looks_like_off(data)) {
        r.format = "off";
        raw = io::read_off(data);
      } else {
        // Only formats assimp names by their extension: guessing from the content, it hands
        // what it does not recognise to its lenient OBJ reader, whose complaint misleads.
        if (ext.empty()) throw io::ReadFailure("the file name has no extension, so its mesh format is unknown");
        if (!Assimp::Importer().IsExtensionSupported("." + ext)) {
          throw io::ReadFailure("unknown mesh format '." + ext +
                                "' (STL, OBJ, PLY, OFF, glTF/GLB and the others assimp reads are known)");
        }
        r.format = ext;
        if (ext == "stl") io::check_stl(data);
        if (ext == "gltf" || ext == "glb") io::check_gltf(data, ext);
      }
    }
    if (r.format != "ply" && r.format != "off") {
      std::vector<std::string> log;
      raw = io::read_assimp(path, &log);
      for (const auto& line : log) {
        // assimp drops such faces and only says so in its log: a part with holes where the
        // file meant faces must not pass for a good one.
        if (line.find("out-of-range") != std::string::npos)
          throw io::ReadFailure("some faces refer to vertices that do not exist (out-of-range vertex indices)");
        raw.warnings.push_back("assimp: " + line);
      }
    }
    return io::process(raw, options, r);
  } catch (const io::ReadFailure& e) {
    throw input_error("cannot read workpiece '" + path + "': " + e.what());
  } catch (const std::bad_alloc&) {
    throw input_error("cannot read workpiece '" + path + "': out of memory while reading it");
  }
}

void write_stl(const std::string& path, const Mesh& mesh) {
  std::string out(80, '\0');
  const std::string_view header = "binary STL written by sprayplan, lengths in mm";  // must not start with "solid"
  std::copy(header.begin(), header.end(), out.begin());
  auto put = [&out](auto v) {
    unsigned char b[sizeof v];
    std::memcpy(b, &v, sizeof v);
    if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof v);
    out.append(reinterpret_cast<const char*>(b), sizeof v);
  };
  put(static_cast<std::uint32_t>(mesh.num_faces()));
  out.reserve(out.size() + 50 * static_cast<std::size_t>(mesh.num_faces()));
  const Points normals = face_normals(mesh);
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) put(static_cast<float>(normals(f, k)));
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) put(static_cast<float>(mesh.vertices(mesh.faces(f, c), k)));
    put(std::uint16_t{0});
  }
  io::write_file(path, out);
}

void write_obj(const std::string& path, const Mesh& mesh) {
  std::string out = "# written by sprayplan, lengths in mm\n";
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    out += "v";
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      out += io::format_double(mesh.vertices(v, k));
    }
    out += "\n";
  }
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    out += "f";
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      out += std::to_string(mesh.faces(f, k) + 1);  // OBJ counts from 1
    }
    out += "\n";
  }
  io::write_file(path, out);
}

namespace detail {
Mesh read_with_assimp(const std::string& path) {
  try {
    io::RawMesh raw = io::read_assimp(path, nullptr);
    Mesh mesh;
    const auto nv = static_cast<Index>(raw.xyz.size() / 3);
    mesh.vertices = Eigen::Map<const Points>(raw.xyz.data(), nv, 3);
    mesh.faces = Eigen::Map<const Triangles>(raw.triangles.data(), static_cast<Index>(raw.triangles.size() / 3), 3);
    return mesh;
  } catch (const io::ReadFailure& e) {
    throw input_error("cannot read '" + path + "' with assimp: " + e.what());
  }
}
}  // namespace detail

}  // namespace sprayplan
