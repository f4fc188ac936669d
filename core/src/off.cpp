// OFF reading (Geomview's Object File Format, ASCII). Our own reader: assimp 5.2.5's clamps
// out-of-range vertex indices to the last vertex and drops faces of more than 9 corners, both
// silently, and reads coordinates as float.

#include <charconv>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "mesh_io_internal.h"

namespace sprayplan::io {
namespace {

struct Line {
  std::vector<std::string_view> words;
  int number = 0;
};

class Lines {
 public:
  explicit Lines(std::string_view data) : data_(data) {}

  // The next line with words in it, comments ('#' to the end of the line) removed.
  bool next(Line& line) {
    while (pos_ < data_.size()) {
      std::size_t nl = data_.find('\n', pos_);
      if (nl == std::string_view::npos) nl = data_.size();
      std::string_view text = data_.substr(pos_, nl - pos_);
      pos_ = nl + 1;
      ++number_;
      if (const std::size_t hash = text.find('#'); hash != std::string_view::npos) text = text.substr(0, hash);
      line.words.clear();
      line.number = number_;
      std::size_t i = 0;
      while (i < text.size()) {
        while (i < text.size() && is_space(text[i])) ++i;
        const std::size_t start = i;
        while (i < text.size() && !is_space(text[i])) ++i;
        if (i > start) line.words.push_back(text.substr(start, i - start));
      }
      if (!line.words.empty()) return true;
    }
    return false;
  }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

  std::string_view data_;
  std::size_t pos_ = 0;
  int number_ = 0;
};

struct Keyword {
  bool valid = false;
  bool homogeneous = false;  // "4OFF": a fourth coordinate w divides the others
  bool n_dim = false;        // "nOFF": the dimension follows
};

Keyword parse_keyword(std::string_view w) {
  Keyword k;
  if (w.size() < 3 || w.substr(w.size() - 3) != "OFF") return k;
  std::string_view prefix = w.substr(0, w.size() - 3);
  // The prefixes come in this order: ST, C, N, 4, n.
  for (std::string_view p : {"ST", "C", "N", "4", "n"}) {
    if (prefix.substr(0, p.size()) == p) {
      if (p == "4") k.homogeneous = true;
      if (p == "n") k.n_dim = true;
      prefix.remove_prefix(p.size());
    }
  }
  k.valid = prefix.empty();
  return k;
}

[[noreturn]] void fail_at(const Line& line, const std::string& why) {
  throw ReadFailure("line " + std::to_string(line.number) + ": " + why);
}

double number(const Line& line, std::size_t k, const char* what) {
  if (k >= line.words.size()) fail_at(line, std::string("expected ") + what);
  std::string_view w = line.words[k];
  const char* b = w.data();
  const char* e = w.data() + w.size();
  if (b != e && *b == '+') ++b;
  double v = 0;
  const auto [p, ec] = std::from_chars(b, e, v);
  if (ec == std::errc::result_out_of_range) return std::numeric_limits<double>::infinity();
  if (ec != std::errc() || p != e) fail_at(line, std::string("expected ") + what + ", found '" + quote_token(w) + "'");
  return v;
}

std::int64_t integer(const Line& line, std::size_t k, const char* what) {
  if (k >= line.words.size()) fail_at(line, std::string("expected ") + what);
  const std::string_view w = line.words[k];
  std::int64_t v = 0;
  const auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
  if (ec != std::errc() || p != w.data() + w.size())
    fail_at(line, std::string("expected ") + what + ", found '" + quote_token(w) + "'");
  return v;
}

}  // namespace

bool looks_like_off(std::string_view data) {
  std::size_t i = 0;
  while (i < data.size() && (data[i] == ' ' || data[i] == '\t' || data[i] == '\r' || data[i] == '\n')) ++i;
  std::size_t j = i;
  while (j < data.size() && data[j] > ' ' && data[j] != '#') ++j;
  return parse_keyword(data.substr(i, j - i)).valid;
}

RawMesh read_off(std::string_view data) {
  Lines lines(data);
  Line line;
  if (!lines.next(line)) throw ReadFailure("OFF file has no header");
  std::size_t k = 0;  // the next word of `line` to read
  const Keyword kw = parse_keyword(line.words[0]);
  if (kw.valid) {
    if (line.words.size() > 1 && line.words[1] == "BINARY") throw ReadFailure("binary OFF is not supported");
    k = 1;
  }
  auto next_word_line = [&](const char* what) {
    if (k < line.words.size()) return;
    if (!lines.next(line)) throw ReadFailure(std::string("OFF header ends before ") + what);
    k = 0;
  };
  if (kw.n_dim) {
    next_word_line("the dimension");
    const std::int64_t dim = integer(line, k++, "the dimension");
    if (dim != 3) fail_at(line, "only 3-dimensional OFF is supported, this file has dimension " + std::to_string(dim));
  }
  next_word_line("the vertex and face counts");
  if (!kw.valid) {
    // A headerless OFF starts with its counts; anything else is not an OFF file.
    std::int64_t dummy = 0;
    const std::string_view w = line.words[0];
    const auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), dummy);
    if (ec != std::errc() || p != w.data() + w.size())
      throw ReadFailure("not an OFF file: it starts with neither 'OFF' nor the vertex and face counts");
  }
  const std::int64_t nv = integer(line, k++, "the vertex count");
  next_word_line("the face count");
  const std::int64_t nf = integer(line, k++, "the face count");
  if (nv < 0 || nf < 0) fail_at(line, "negative vertex or face count");
  if (nv > std::numeric_limits<Index>::max() || nf > std::numeric_limits<Index>::max())
    fail_at(line, "too many vertices or faces");
  // The edge count, if any, is ignored: it is optional in practice and often wrong.

  RawMesh raw;
  // Every vertex or face takes a line of at least two bytes: a corrupt count cannot allocate more.
  const auto room = static_cast<std::int64_t>(data.size() / 2 + 1);
  raw.xyz.reserve(static_cast<std::size_t>(3 * std::min(nv, room)));
  raw.triangles.reserve(static_cast<std::size_t>(3 * std::min(nf, room)));
  for (std::int64_t v = 0; v < nv; ++v) {
    if (!lines.next(line)) {
      throw ReadFailure("file is truncated (expected " + std::to_string(nv) + " vertices, found " + std::to_string(v) +
                        ")");
    }
    double p[3];
    for (int c = 0; c < 3; ++c) p[c] = number(line, static_cast<std::size_t>(c), "a coordinate");
    if (kw.homogeneous) {
      const double w = number(line, 3, "the homogeneous coordinate w");
      for (double& c : p) c /= w;
    }
    raw.xyz.insert(raw.xyz.end(), p, p + 3);
  }
  for (std::int64_t f = 0; f < nf; ++f) {
    if (!lines.next(line)) {
      throw ReadFailure("file is truncated (expected " + std::to_string(nf) + " faces, found " + std::to_string(f) +
                        ")");
    }
    const std::int64_t n = integer(line, 0, "the number of the face's vertices");
    if (n < 0 || static_cast<std::size_t>(n) + 1 > line.words.size()) {
      fail_at(line, "face " + std::to_string(f) + " says it has " + std::to_string(n) + " vertices but lists " +
                        std::to_string(line.words.size() - 1) + " numbers");
    }
    auto corner = [&](std::int64_t c) {
      const std::int64_t i = integer(line, static_cast<std::size_t>(1 + c), "a vertex index");
      if (i < 0 || i >= nv) {
        fail_at(line, "face " + std::to_string(f) + " refers to vertex " + std::to_string(i) + ", but there are " +
                          std::to_string(nv) + " vertices (numbered from 0)");
      }
      return static_cast<Index>(i);
    };
    if (n < 3) {
      for (std::int64_t c = 0; c < n; ++c) corner(c);
      ++raw.short_faces;
      continue;
    }
    // A polygon becomes a fan around its first corner.
    const Index first = corner(0);
    Index prev = corner(1);
    for (std::int64_t c = 2; c < n; ++c) {
      const Index cur = corner(c);
      raw.triangles.insert(raw.triangles.end(), {first, prev, cur});
      prev = cur;
    }
    if (raw.triangles.size() / 3 > static_cast<std::size_t>(std::numeric_limits<Index>::max()))
      throw ReadFailure("OFF file has too many triangles");
  }
  return raw;
}

}  // namespace sprayplan::io
