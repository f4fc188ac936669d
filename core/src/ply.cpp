// PLY reading and writing (http://paulbourke.net/dataformats/ply/). Our own reader because
// assimp drops custom vertex properties, and `target_mm` is how a per-vertex target arrives
// (SPEC §7).

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "mesh_io_internal.h"
#include "sprayplan/error.h"
#include "sprayplan/mesh_io.h"

namespace sprayplan {
namespace io {
namespace {

enum class PlyType : std::uint8_t { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

std::optional<PlyType> parse_type(std::string_view s) {
  if (s == "char" || s == "int8") return PlyType::kInt8;
  if (s == "uchar" || s == "uint8") return PlyType::kUInt8;
  if (s == "short" || s == "int16") return PlyType::kInt16;
  if (s == "ushort" || s == "uint16") return PlyType::kUInt16;
  if (s == "int" || s == "int32") return PlyType::kInt32;
  if (s == "uint" || s == "uint32") return PlyType::kUInt32;
  if (s == "float" || s == "float32") return PlyType::kFloat32;
  if (s == "double" || s == "float64") return PlyType::kFloat64;
  return std::nullopt;
}

std::size_t type_size(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUInt8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUInt16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUInt32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

bool is_integer(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

struct Property {
  std::string name;
  PlyType type = PlyType::kFloat32;  // of the values (of the items, for a list)
  bool list = false;
  PlyType count_type = PlyType::kUInt8;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
};

enum class Encoding { kAscii, kBinaryLittle, kBinaryBig };

struct Header {
  Encoding encoding = Encoding::kAscii;
  std::vector<Element> elements;
  std::size_t data_offset = 0;  // first byte after the end_header line
};

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

Header parse_header(std::string_view data) {
  Header h;
  std::size_t pos = 0;
  int line_no = 0;
  bool have_format = false;
  bool last_line = false;  // the line read has no newline: the file ends in the header
  auto next_line = [&](std::string_view& line) {
    if (pos >= data.size()) return false;
    std::size_t nl = data.find('\n', pos);
    last_line = nl == std::string_view::npos;
    if (last_line) nl = data.size();
    line = data.substr(pos, nl - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = std::min(data.size(), nl + 1);
    ++line_no;
    return true;
  };
  std::string_view line;
  if (!next_line(line) || line != "ply") throw ReadFailure("not a PLY file: it does not start with 'ply'");
  for (;;) {
    if (!next_line(line)) throw ReadFailure("file is truncated in the PLY header (no end_header line)");
    const auto w = split_words(line);
    auto bad = [&](const std::string& why) {
      return ReadFailure("PLY header line " + std::to_string(line_no) + " '" + quote_token(line) + "': " + why);
    };
    if (last_line && !(w.size() == 1 && w[0] == "end_header"))
      throw ReadFailure("file is truncated in the PLY header (no end_header line)");
    if (w.empty()) continue;
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    if (w[0] == "format") {
      if (w.size() != 3) throw bad("expected 'format ascii|binary_little_endian|binary_big_endian 1.0'");
      if (w[1] == "ascii") {
        h.encoding = Encoding::kAscii;
      } else if (w[1] == "binary_little_endian") {
        h.encoding = Encoding::kBinaryLittle;
      } else if (w[1] == "binary_big_endian") {
        h.encoding = Encoding::kBinaryBig;
      } else {
        throw bad("unknown format");
      }
      if (w[2].substr(0, 1) != "1") throw bad("only PLY version 1 is known");
      have_format = true;
    } else if (w[0] == "element") {
      if (w.size() != 3) throw bad("expected 'element NAME COUNT'");
      Element e;
      e.name = std::string(w[1]);
      const auto [p, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (ec != std::errc() || p != w[2].data() + w[2].size()) throw bad("the count is not a non-negative integer");
      h.elements.push_back(std::move(e));
    } else if (w[0] == "property") {
      if (h.elements.empty()) throw bad("a property before any element");
      Property prop;
      if (w.size() == 5 && w[1] == "list") {
        const auto ct = parse_type(w[2]), it = parse_type(w[3]);
        if (!ct || !it) throw bad("unknown type");
        if (!is_integer(*ct)) throw bad("a list count must have an integer type");
        prop.list = true;
        prop.count_type = *ct;
        prop.type = *it;
        prop.name = std::string(w[4]);
      } else if (w.size() == 3) {
        const auto t = parse_type(w[1]);
        if (!t) throw bad("unknown type");
        prop.type = *t;
        prop.name = std::string(w[2]);
      } else {
        throw bad("expected 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME'");
      }
      h.elements.back().props.push_back(std::move(prop));
    } else {
      throw bad("unknown keyword");
    }
  }
  if (!have_format) throw ReadFailure("PLY header has no format line");
  h.data_offset = pos;
  return h;
}

// Thrown by a data source that runs out of bytes or tokens; read_body names the element.
struct Truncated {};

class BinarySource {
 public:
  BinarySource(std::string_view data, bool big_endian)
      : p_(reinterpret_cast<const unsigned char*>(data.data())),
        end_(p_ + data.size()),
        swap_(big_endian != (std::endian::native == std::endian::big)) {}

  double scalar(PlyType t, const std::string& /*name*/) {
    const std::size_t n = type_size(t);
    if (static_cast<std::size_t>(end_ - p_) < n) throw Truncated{};
    unsigned char b[8];
    std::memcpy(b, p_, n);
    p_ += n;
    if (swap_) std::reverse(b, b + n);
    switch (t) {
      case PlyType::kInt8:
        return static_cast<double>(static_cast<std::int8_t>(b[0]));
      case PlyType::kUInt8:
        return static_cast<double>(b[0]);
      case PlyType::kInt16:
        return static_cast<double>(load<std::int16_t>(b));
      case PlyType::kUInt16:
        return static_cast<double>(load<std::uint16_t>(b));
      case PlyType::kInt32:
        return static_cast<double>(load<std::int32_t>(b));
      case PlyType::kUInt32:
        return static_cast<double>(load<std::uint32_t>(b));
      case PlyType::kFloat32:
        return static_cast<double>(load<float>(b));
      case PlyType::kFloat64:
        return load<double>(b);
    }
    return 0;
  }

  void skip(PlyType t, std::uint64_t n, const std::string& /*name*/) {
    const std::uint64_t bytes = n * type_size(t);
    if (static_cast<std::uint64_t>(end_ - p_) < bytes) throw Truncated{};
    p_ += bytes;
  }

  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

 private:
  template <class T>
  static T load(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }

  const unsigned char* p_;
  const unsigned char* end_;
  bool swap_;
};

class AsciiSource {
 public:
  AsciiSource(std::string_view data, int first_line) : data_(data), line_(first_line) {}

  double scalar(PlyType t, const std::string& name) {
    const std::string_view tok = token();
    const char* b = tok.data();
    const char* e = tok.data() + tok.size();
    if (is_integer(t)) {
      if (b != e && *b == '+') ++b;
      std::int64_t v = 0;
      const auto [p, ec] = std::from_chars(b, e, v);
      if (ec != std::errc() || p != e) fail_token(tok, name, "an integer");
      return static_cast<double>(v);
    }
    if (b != e && *b == '+') ++b;
    double v = 0;
    const auto [p, ec] = std::from_chars(b, e, v);
    // Out-of-range values ("1e999") are reported as such by from_chars; they are inf here too.
    if (ec == std::errc::result_out_of_range) return std::numeric_limits<double>::infinity();
    if (ec != std::errc() || p != e) fail_token(tok, name, "a number");
    return v;
  }

  void skip(PlyType t, std::uint64_t n, const std::string& name) {
    for (std::uint64_t i = 0; i < n; ++i) scalar(t, name);
  }

  std::size_t remaining() const { return data_.size() - pos_; }

 private:
  std::string_view token() {
    while (pos_ < data_.size() && is_space(data_[pos_])) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= data_.size()) throw Truncated{};
    const std::size_t start = pos_;
    while (pos_ < data_.size() && !is_space(data_[pos_])) ++pos_;
    return data_.substr(start, pos_ - start);
  }

  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }

  [[noreturn]] void fail_token(std::string_view tok, const std::string& name, const char* what) const {
    throw ReadFailure("line " + std::to_string(line_) + ": expected " + what + " for property '" + name + "', found '" +
                      quote_token(tok) + "'");
  }

  std::string_view data_;
  std::size_t pos_ = 0;
  int line_;
};

std::string plural(const Element& e) {
  if (e.name == "vertex") return "vertices";
  if (e.name == "face") return "faces";
  return "'" + e.name + "' items";
}

template <class Source>
RawMesh read_body(const Header& h, Source& src) {
  const Element* vertex = nullptr;
  const Element* face = nullptr;
  for (const Element& e : h.elements) {
    if (e.name == "vertex" && !vertex) vertex = &e;
    if (e.name == "face" && !face) face = &e;
  }
  if (!vertex) throw ReadFailure("PLY file has no 'vertex' element");
  if (vertex->count > static_cast<std::uint64_t>(std::numeric_limits<Index>::max()))
    throw ReadFailure("PLY file has too many vertices (" + std::to_string(vertex->count) + ")");
  const auto nv = static_cast<Index>(vertex->count);

  // Slots of the vertex properties we keep: 0..2 = x, y, z, 3 = target_mm, 4 = mask, -1 = skipped.
  std::vector<int> slot(vertex->props.size(), -1);
  bool has_target = false, has_mask = false;
  {
    const char* names[5] = {"x", "y", "z", "target_mm", "mask"};
    for (int s = 0; s < 5; ++s) {
      bool found = false;
      for (std::size_t k = 0; k < vertex->props.size(); ++k) {
        if (vertex->props[k].name != names[s]) continue;
        if (vertex->props[k].list) throw ReadFailure(std::string("PLY vertex property '") + names[s] + "' is a list");
        slot[k] = s;
        found = true;
        break;
      }
      if (s < 3 && !found) throw ReadFailure(std::string("PLY vertex element has no property '") + names[s] + "'");
      if (s == 3) has_target = found;
      if (s == 4) has_mask = found;
    }
  }
  int index_prop = -1;
  if (face) {
    for (std::size_t k = 0; k < face->props.size(); ++k) {
      if (face->props[k].name == "vertex_indices" || face->props[k].name == "vertex_index") {
        if (!face->props[k].list) throw ReadFailure("PLY face property '" + face->props[k].name + "' is not a list");
        index_prop = static_cast<int>(k);
        break;
      }
    }
    if (index_prop < 0) throw ReadFailure("PLY face element has no 'vertex_indices' list");
  }

  RawMesh raw;
  // Reserve no more than the data could hold: a corrupt count must not allocate gigabytes.
  const std::uint64_t room = src.remaining() / 2 + 1;
  raw.xyz.reserve(3 * std::min<std::uint64_t>(vertex->count, room));
  if (has_target) raw.target_mm.reserve(std::min<std::uint64_t>(vertex->count, room));
  if (has_mask) raw.mask.reserve(std::min<std::uint64_t>(vertex->count, room));
  if (face) raw.triangles.reserve(3 * std::min<std::uint64_t>(face->count, room));

  std::vector<double> poly;
  for (const Element& e : h.elements) {
    const bool is_vertex = &e == vertex;
    const bool is_face = &e == face;
    // Every item with a property takes at least a byte (binary) or a token (ASCII), so a count
    // larger than the file can hold ends in Truncated after at most the file's size in steps,
    // and the reservations above are capped by the size too. Items without properties take
    // nothing: there is nothing to read whatever the count, and looping over 2^64 - 1 of them
    // would never end.
    if (e.props.empty()) continue;
    std::uint64_t i = 0;
    try {
      for (; i < e.count; ++i) {
        double v[5] = {0, 0, 0, 0, 0};
        for (std::size_t k = 0; k < e.props.size(); ++k) {
          const Property& p = e.props[k];
          if (p.list) {
            const double n = src.scalar(p.count_type, p.name);
            if (n < 0) {
              throw ReadFailure(plural(e) + " item " + std::to_string(i) + ": negative list length for '" + p.name +
                                "'");
            }
            const auto count = static_cast<std::uint64_t>(n);
            if (is_face && static_cast<int>(k) == index_prop) {
              // Grown as values arrive, so that a corrupt length cannot allocate gigabytes.
              poly.clear();
              for (std::uint64_t j = 0; j < count; ++j) poly.push_back(src.scalar(p.type, p.name));
            } else {
              src.skip(p.type, count, p.name);
            }
          } else {
            const double x = src.scalar(p.type, p.name);
            if (is_vertex && slot[k] >= 0) v[slot[k]] = x;
          }
        }
        if (is_vertex) {
          raw.xyz.insert(raw.xyz.end(), v, v + 3);
          if (has_target) raw.target_mm.push_back(v[3]);
          if (has_mask) raw.mask.push_back(v[4]);
        } else if (is_face) {
          for (const double x : poly) {
            if (!(x >= 0 && x < nv) || x != std::floor(x)) {
              throw ReadFailure("face " + std::to_string(i) + " refers to vertex " + format_double(x) +
                                ", but there are " + std::to_string(nv) + " vertices (numbered from 0)");
            }
          }
          if (poly.size() < 3) {
            ++raw.short_faces;
            continue;
          }
          // A polygon becomes a fan around its first corner.
          for (std::size_t c = 1; c + 1 < poly.size(); ++c) {
            raw.triangles.push_back(static_cast<Index>(poly[0]));
            raw.triangles.push_back(static_cast<Index>(poly[c]));
            raw.triangles.push_back(static_cast<Index>(poly[c + 1]));
          }
          if (raw.triangles.size() / 3 > static_cast<std::size_t>(std::numeric_limits<Index>::max()))
            throw ReadFailure("PLY file has too many triangles");
        }
      }
    } catch (const Truncated&) {
      throw ReadFailure("file is truncated (expected " + std::to_string(e.count) + " " + plural(e) + ", found " +
                        std::to_string(i) + ")");
    }
  }
  return raw;
}

}  // namespace

RawMesh read_ply(std::string_view data) {
  const Header h = parse_header(data);
  const std::string_view body = data.substr(h.data_offset);
  if (h.encoding == Encoding::kAscii) {
    // The body's first line is the one after end_header; count header lines for messages.
    const int first_line = 1 + static_cast<int>(std::count(data.begin(), data.begin() + h.data_offset, '\n'));
    AsciiSource src(body, first_line);
    return read_body(h, src);
  }
  BinarySource src(body, h.encoding == Encoding::kBinaryBig);
  return read_body(h, src);
}

}  // namespace io

namespace {

void check_property_name(const std::string& name, std::set<std::string>& taken) {
  if (name.empty()) throw std::invalid_argument("write_ply: a property has an empty name");
  for (const char c : name) {
    if (static_cast<unsigned char>(c) <= ' ' || static_cast<unsigned char>(c) >= 127)
      throw std::invalid_argument("write_ply: property name '" + name + "' has a space or a non-ASCII character");
  }
  if (!taken.insert(name).second) throw std::invalid_argument("write_ply: property '" + name + "' is given twice");
}

template <class T>
void put(std::string& out, T v) {
  static_assert(std::endian::native == std::endian::little || std::endian::native == std::endian::big);
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
  out.append(reinterpret_cast<const char*>(b), sizeof(T));
}

void put_text(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void put_text(std::string& out, long long v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace

void write_ply(const std::string& path, const Mesh& mesh, const std::vector<PlyVertexProperty>& props,
               const PlyWriteOptions& options) {
  const Index nv = mesh.num_vertices();
  std::set<std::string> taken = {"x", "y", "z", "red", "green", "blue"};
  std::vector<PlyVertexProperty> all = props;
  for (const auto& p : all) {
    check_property_name(p.name, taken);
    if (p.values == nullptr || p.values->size() != nv) {
      throw std::invalid_argument("write_ply: property '" + p.name + "' does not have one value per vertex");
    }
  }
  if (mesh.has_target() && !taken.count("target_mm")) all.push_back({"target_mm", &mesh.vertex_target_mm});
  if (mesh.has_mask() && !taken.count("mask")) all.push_back({"mask", &mesh.vertex_mask});
  if (options.colors && options.colors->rows() != nv)
    throw std::invalid_argument("write_ply: colours do not have one row per vertex");

  std::string out;
  out += "ply\n";
  out += options.binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out += "comment written by sprayplan " SPRAYPLAN_VERSION ", lengths in mm\n";
  out += "element vertex " + std::to_string(nv) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  for (const auto& p : all) out += "property double " + p.name + "\n";
  if (options.colors) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "element face " + std::to_string(mesh.num_faces()) + "\n";
  out += "property list uchar int vertex_indices\n";
  out += "end_header\n";

  if (options.binary) {
    out.reserve(out.size() + static_cast<std::size_t>(nv) * (24 + 8 * all.size() + 3) +
                static_cast<std::size_t>(mesh.num_faces()) * 13);
    for (Index v = 0; v < nv; ++v) {
      for (int k = 0; k < 3; ++k) put(out, mesh.vertices(v, k));
      for (const auto& p : all) put(out, (*p.values)[v]);
      if (options.colors)
        for (int k = 0; k < 3; ++k) put(out, (*options.colors)(v, k));
    }
    for (Index f = 0; f < mesh.num_faces(); ++f) {
      put(out, std::uint8_t{3});
      for (int k = 0; k < 3; ++k) put(out, static_cast<std::int32_t>(mesh.faces(f, k)));
    }
  } else {
    for (Index v = 0; v < nv; ++v) {
      for (int k = 0; k < 3; ++k) {
        if (k) out += ' ';
        put_text(out, mesh.vertices(v, k));
      }
      for (const auto& p : all) {
        out += ' ';
        put_text(out, (*p.values)[v]);
      }
      if (options.colors) {
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          put_text(out, static_cast<long long>((*options.colors)(v, k)));
        }
      }
      out += '\n';
    }
    for (Index f = 0; f < mesh.num_faces(); ++f) {
      out += '3';
      for (int k = 0; k < 3; ++k) {
        out += ' ';
        put_text(out, static_cast<long long>(mesh.faces(f, k)));
      }
      out += '\n';
    }
  }
  io::write_file(path, out);
}

}  // namespace sprayplan
