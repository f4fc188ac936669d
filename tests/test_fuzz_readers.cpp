// Mutation fuzzing of the workpiece readers: small valid files of every format, made here, then
// byte and bit flips, coordinates blown up to 1e5–1e12, and truncations, with a fixed seed. Each
// mutant is loaded (and its run budget estimated) in a forked child under a 1 GiB address-space
// limit and a 5 s alarm; the child must end normally, the file read or refused with a
// sprayplan::Error. A signal, a timeout or any other exception is a failure, and the mutant is
// kept under tmp/fuzz_readers/ for the record.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "sprayplan/budget.h"
#include "sprayplan/error.h"
#include "sprayplan/mesh_io.h"
#include "sprayplan/planner.h"
#include "sprayplan/shapes.h"
#include "test_files.h"

namespace sprayplan {
namespace {

namespace fs = std::filesystem;
using test::base64;
using test::read_all;

constexpr std::uint64_t kSeed = 20261217;
constexpr int kMutantsPerSeed = 45;
constexpr int kChildAlarmS = 5;
constexpr rlim_t kChildAddressSpace = rlim_t{1} << 30;
// Child exit codes.
constexpr int kLoadedOrRefused = 0, kOtherException = 1, kBadAlloc = 2;

fs::path fuzz_dir() {
  fs::path dir = fs::path(SPRAYPLAN_TEST_TMP_DIR) / "fuzz_readers";
  fs::create_directories(dir);
  return dir;
}

void write_all(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

template <class T>
void append(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

/// A valid file and where its binary coordinates are. glTF keeps its coordinates in a buffer
/// that `wrap` turns into the file, so that a coordinate can be changed before the wrapping.
struct Seed {
  std::string name, ext;
  std::string payload;                                  // the file, or the glTF buffer
  std::function<std::string(const std::string&)> wrap;  // payload -> file
  std::vector<std::size_t> coordinates;                 // byte offsets of the coordinates in payload
  int coordinate_bytes = 0;                             // 4 (float), 8 (double); 0: text, tokens are found
};

std::string identity(const std::string& s) { return s; }

std::string gltf_json(const Mesh& m, std::size_t index_bytes, std::size_t position_bytes, const std::string& uri) {
  const Eigen::AlignedBox3d box = bounding_box(m);
  std::ostringstream j;
  j.precision(9);
  j << R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],)"
    << R"("meshes": [{"primitives": [{"attributes": {"POSITION": 1}, "indices": 0}]}],)"
    << R"("buffers": [{"byteLength": )" << index_bytes + position_bytes << uri << "}],"
    << R"("bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": )" << index_bytes
    << R"(, "target": 34963}, {"buffer": 0, "byteOffset": )" << index_bytes << R"(, "byteLength": )" << position_bytes
    << R"(, "target": 34962}],)"
    << R"("accessors": [{"bufferView": 0, "componentType": 5125, "count": )" << 3 * m.num_faces()
    << R"(, "type": "SCALAR"}, {"bufferView": 1, "componentType": 5126, "count": )" << m.num_vertices()
    << R"(, "type": "VEC3", "min": [)" << box.min().x() << ", " << box.min().y() << ", " << box.min().z()
    << "], \"max\": [" << box.max().x() << ", " << box.max().y() << ", " << box.max().z() << "]}]}";
  return j.str();
}

std::vector<Seed> make_seeds() {
  ShapeOptions so;
  so.edge_length_mm = 12;  // a few hundred triangles and more than 200 vertices
  const Mesh m = generate_shape(Shape::kSphere, so);
  const fs::path dir = fuzz_dir();
  std::vector<Seed> seeds;

  // PLY, binary and ASCII, through the project's writer, with an element of no properties
  // added (legal, and zero bytes whatever its count: a count mutation must not make it a loop).
  const auto with_empty_element = [](std::string ply) {
    return ply.insert(ply.find("element vertex"), "element marker 1\n");
  };
  write_ply((dir / "seed_bin.ply").string(), m);
  Seed pb{"ply-binary", "ply", with_empty_element(read_all(dir / "seed_bin.ply")), identity, {}, 8};
  const std::size_t body = pb.payload.find("end_header\n") + 11;
  for (Index v = 0; v < m.num_vertices(); ++v)
    for (int k = 0; k < 3; ++k) pb.coordinates.push_back(body + 24 * static_cast<std::size_t>(v) + 8 * k);
  seeds.push_back(pb);
  PlyWriteOptions ascii;
  ascii.binary = false;
  write_ply((dir / "seed_ascii.ply").string(), m, {}, ascii);
  seeds.push_back({"ply-ascii", "ply", with_empty_element(read_all(dir / "seed_ascii.ply")), identity, {}, 0});

  // STL: binary through the writer, ASCII by hand.
  write_stl((dir / "seed_bin.stl").string(), m);
  Seed sb{"stl-binary", "stl", read_all(dir / "seed_bin.stl"), identity, {}, 4};
  for (Index f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 9; ++c) sb.coordinates.push_back(84 + 50 * static_cast<std::size_t>(f) + 12 + 4 * c);
  seeds.push_back(sb);
  std::ostringstream stl;
  stl.precision(9);
  stl << "solid seed\n";
  const Points fn = face_normals(m);
  for (Index f = 0; f < m.num_faces(); ++f) {
    stl << " facet normal " << fn(f, 0) << " " << fn(f, 1) << " " << fn(f, 2) << "\n  outer loop\n";
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d p = m.corner(f, c);
      stl << "   vertex " << p.x() << " " << p.y() << " " << p.z() << "\n";
    }
    stl << "  endloop\n endfacet\n";
  }
  stl << "endsolid seed\n";
  seeds.push_back({"stl-ascii", "stl", stl.str(), identity, {}, 0});

  // OBJ through the writer, OFF by hand.
  write_obj((dir / "seed.obj").string(), m);
  seeds.push_back({"obj", "obj", read_all(dir / "seed.obj"), identity, {}, 0});
  std::ostringstream off;
  off.precision(17);
  off << "OFF\n" << m.num_vertices() << " " << m.num_faces() << " 0\n";
  for (Index v = 0; v < m.num_vertices(); ++v)
    off << m.vertices(v, 0) << " " << m.vertices(v, 1) << " " << m.vertices(v, 2) << "\n";
  for (Index f = 0; f < m.num_faces(); ++f)
    off << "3 " << m.faces(f, 0) << " " << m.faces(f, 1) << " " << m.faces(f, 2) << "\n";
  seeds.push_back({"off", "off", off.str(), identity, {}, 0});

  // glTF (buffer as a data URI) and GLB (buffer in the BIN chunk): uint32 indices, float positions.
  std::string buffer;
  for (Index f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) append(buffer, static_cast<std::uint32_t>(m.faces(f, k)));
  const std::size_t index_bytes = buffer.size();
  std::vector<std::size_t> float_offsets;
  for (Index v = 0; v < m.num_vertices(); ++v)
    for (int k = 0; k < 3; ++k) {
      float_offsets.push_back(buffer.size());
      append(buffer, static_cast<float>(m.vertices(v, k)));
    }
  const std::size_t position_bytes = buffer.size() - index_bytes;
  const auto gltf = [m, index_bytes, position_bytes](const std::string& buf) {
    return gltf_json(m, index_bytes, position_bytes,
                     ", \"uri\": \"data:application/octet-stream;base64," + base64(buf) + "\"");
  };
  seeds.push_back({"gltf", "gltf", buffer, gltf, float_offsets, 4});
  const auto glb = [m, index_bytes, position_bytes](const std::string& buf) {
    std::string json = gltf_json(m, index_bytes, position_bytes, "");
    while (json.size() % 4) json += ' ';
    std::string bin = buf;
    while (bin.size() % 4) bin += '\0';
    std::string out = "glTF";
    append(out, std::uint32_t{2});
    append(out, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
    append(out, static_cast<std::uint32_t>(json.size()));
    out += "JSON" + json;
    append(out, static_cast<std::uint32_t>(bin.size()));
    out += std::string("BIN\0", 4) + bin;
    return out;
  };
  seeds.push_back({"glb", "glb", buffer, glb, float_offsets, 4});
  return seeds;
}

/// A value far from the part: ±10^[5, 12] mm, as a corrupt exponent would make it.
double huge(std::mt19937_64& rng) {
  const double e = std::uniform_real_distribution<double>(5, 12)(rng);
  return (rng() & 1 ? 1 : -1) * std::pow(10.0, e);
}

/// Byte ranges of the number tokens of a text file.
std::vector<std::pair<std::size_t, std::size_t>> number_tokens(const std::string& text) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    const std::size_t b = i;
    while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i == b) continue;
    const std::string tok = text.substr(b, i - b);
    char* end = nullptr;
    std::strtod(tok.c_str(), &end);
    if (end && *end == '\0') out.emplace_back(b, i - b);
  }
  return out;
}

struct Mutant {
  std::string kind;
  std::string bytes;
};

Mutant mutate(const Seed& s, std::mt19937_64& rng, int round) {
  auto pick = [&](std::size_t n) { return static_cast<std::size_t>(rng() % std::max<std::size_t>(n, 1)); };
  std::string payload = s.payload;
  const int kind = round % 5;
  if (kind == 0) {  // a coordinate far out, bit pattern of float or double, or a text token
    if (s.coordinate_bytes > 0) {
      const int count = 1 + static_cast<int>(rng() % 2);
      for (int c = 0; c < count; ++c) {
        const std::size_t at = s.coordinates[pick(s.coordinates.size())];
        if (s.coordinate_bytes == 4) {
          const float v = static_cast<float>(huge(rng));
          std::memcpy(&payload[at], &v, 4);
        } else {
          const double v = huge(rng);
          std::memcpy(&payload[at], &v, 8);
        }
      }
    } else {
      const auto tokens = number_tokens(payload);
      if (!tokens.empty()) {
        const auto [b, n] = tokens[pick(tokens.size())];
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.9g", huge(rng));
        payload.replace(b, n, buf);
      }
    }
    return {"coordinate", s.wrap(payload)};
  }
  std::string file = s.wrap(payload);
  if (kind == 1) {  // random bytes anywhere
    const int count = 1 + static_cast<int>(rng() % 16);
    for (int c = 0; c < count; ++c) file[pick(file.size())] = static_cast<char>(rng() & 0xff);
    return {"bytes", file};
  }
  if (kind == 2) {  // single bits, biased to the header where the counts are
    const int count = 1 + static_cast<int>(rng() % 3);
    for (int c = 0; c < count; ++c) {
      const std::size_t at = rng() % 2 ? pick(std::min<std::size_t>(file.size(), 300)) : pick(file.size());
      file[at] = static_cast<char>(file[at] ^ (1 << (rng() % 8)));
    }
    return {"bits", file};
  }
  if (kind == 3) {  // truncated
    file.resize(pick(file.size()));
    return {"truncated", file};
  }
  // A count replaced by a huge one, systematically: each count in turn, the largest values
  // first. The counts: PLY element counts, the OFF header's, glTF accessor counts, the binary
  // STL's triangle count; for OBJ and ASCII STL the first numbers of the file.
  const int combo = round / 5;
  if (s.ext == "stl" && s.coordinate_bytes > 0) {
    const std::uint32_t values[] = {0xffffffffu, 0x80000000u, 0x7fffffffu, static_cast<std::uint32_t>(rng())};
    std::memcpy(&file[80], &values[combo % 4], 4);
    return {"count", file};
  }
  std::vector<std::pair<std::size_t, std::size_t>> counts;
  const auto tokens = number_tokens(file.substr(0, std::min<std::size_t>(file.size(), 600)));
  if (s.ext == "ply") {
    for (const auto& [b, n] : tokens)
      if (file.rfind("element ", b) != std::string::npos && file.find('\n', file.rfind("element ", b)) > b &&
          file.rfind('\n', b) < file.rfind("element ", b))
        counts.emplace_back(b, n);
  } else if (s.ext == "off") {
    counts.assign(tokens.begin(), tokens.begin() + std::min<std::size_t>(tokens.size(), 2));
  } else if (s.ext == "gltf" || s.ext == "glb") {
    for (std::size_t at = file.find("\"count\": "); at != std::string::npos; at = file.find("\"count\": ", at + 1)) {
      const std::size_t b = at + 9, e = file.find_first_of(",}", b);
      counts.emplace_back(b, e - b);
    }
  } else {
    counts.assign(tokens.begin(), tokens.begin() + std::min<std::size_t>(tokens.size(), 6));
  }
  if (!counts.empty()) {
    const char* big[] = {"18446744073709551615", "9223372036854775807", "4294967295", "2147483648", "-1", "1e300"};
    const auto [b, n] = counts[static_cast<std::size_t>(combo) % counts.size()];
    std::string value = big[(static_cast<std::size_t>(combo) / counts.size()) % std::size(big)];
    if (s.ext == "glb") value.resize(std::min(value.size(), n), ' ');  // the JSON chunk keeps its length
    file.replace(b, n, value);
  }
  return {"count", file};
}

/// In the child: load, then estimate the run, as `sprayplan plan` would.
[[noreturn]] void child(const std::string& path) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // These sanitizers reserve terabytes of shadow address space; deploy/sanitize.sh caps each
  // allocation at the same 1 GiB instead (ASAN_OPTIONS max_allocation_size_mb), and one above
  // it ends the child with a report, a failure as bad_alloc is here.
#else
  const rlimit as{kChildAddressSpace, kChildAddressSpace};
  setrlimit(RLIMIT_AS, &as);
#endif
  alarm(kChildAlarmS);
  int code = kLoadedOrRefused;
  const PlanOptions defaults;
  try {
    const Mesh mesh = load_mesh(path);
    const MeshTopology topo = build_topology(mesh);
    check_budget(mesh, topo, defaults);
  } catch (const Error&) {
    code = kLoadedOrRefused;
  } catch (const std::bad_alloc&) {
    code = kBadAlloc;
  } catch (...) {
    code = kOtherException;
  }
  _exit(code);
}

std::string outcome(int status) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    return sig == SIGALRM ? "timed out (" + std::to_string(kChildAlarmS) + " s)"
                          : "killed by signal " + std::to_string(sig) + " (" + strsignal(sig) + ")";
  }
  const int code = WEXITSTATUS(status);
  if (code == kBadAlloc) return "std::bad_alloc escaped (a count sized an allocation)";
  if (code == kOtherException) return "an exception other than sprayplan::Error escaped";
  return "exit " + std::to_string(code);
}

TEST(FuzzReaders, MutantsLoadOrFailCleanly) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<Seed> seeds = make_seeds();
  const fs::path dir = fuzz_dir();
  // The seeds themselves must load: otherwise the mutants test nothing.
  for (const Seed& s : seeds) {
    const fs::path p = dir / ("seed_" + s.name + "." + s.ext);
    write_all(p, s.wrap(s.payload));
    MeshLoadReport r;
    EXPECT_NO_THROW(load_mesh(p.string(), {}, &r)) << s.name;
    EXPECT_GT(r.input_triangles, 300) << s.name;
  }

  struct Running {
    std::string name, kind;
    fs::path path;
  };
  std::map<pid_t, Running> running;
  std::map<std::string, int> tried;
  int failures = 0, total = 0;
  auto reap_one = [&] {
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    ASSERT_GT(pid, 0);
    const Running r = running.at(pid);
    running.erase(pid);
    if (WIFEXITED(status) && WEXITSTATUS(status) == kLoadedOrRefused) {
      fs::remove(r.path);
      return;
    }
    ++failures;
    ADD_FAILURE() << r.name << " (" << r.kind << " mutant, kept as " << r.path.string() << "): " << outcome(status);
  };
  std::mt19937_64 rng(kSeed);
  for (const Seed& s : seeds) {
    for (int round = 0; round < kMutantsPerSeed; ++round) {
      const Mutant m = mutate(s, rng, round);
      const fs::path path = dir / ("mutant_" + s.name + "_" + std::to_string(round) + "." + s.ext);
      write_all(path, m.bytes);
      ++tried[m.kind];
      ++total;
      std::fflush(nullptr);
      const pid_t pid = fork();
      ASSERT_GE(pid, 0) << std::strerror(errno);
      if (pid == 0) child(path.string());
      running[pid] = {s.name + " #" + std::to_string(round), m.kind, path};
      if (running.size() >= 2) reap_one();  // two at a time: this machine has two cores
    }
  }
  while (!running.empty()) reap_one();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ fuzz     ] %d mutants of %zu seeds in %.1f s (", total, seeds.size(), seconds);
  for (const auto& [kind, n] : tried) std::printf(" %s %d", kind.c_str(), n);
  std::printf(" ), %d failed\n", failures);
  EXPECT_GE(total, 300);
}

}  // namespace
}  // namespace sprayplan
