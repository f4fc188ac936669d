#pragma once
// Shared between the readers (ply.cpp, off.cpp, mesh_io.cpp): a mesh as read, before load_mesh's
// processing, and the exception a reader throws with just the reason (load_mesh adds the path).

#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan::io {

/// The comma-separated cells of one CSV line, each trimmed of blanks (a trailing CR dropped):
/// what the gun table and the panel readings are read with.
inline std::vector<std::string> split_csv_cells(std::string s) {
  if (!s.empty() && s.back() == '\r') s.pop_back();
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    const size_t a = cell.find_first_not_of(" \t"), b = cell.find_last_not_of(" \t");
    out.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
  }
  return out;
}

struct RawMesh {
  std::vector<double> xyz;        // 3 a vertex, file units
  std::vector<double> target_mm;  // empty, or one a vertex
  std::vector<double> mask;       // empty, or one a vertex: 1 masked (bare), 0 coated
  std::vector<Index> triangles;   // 3 a triangle; readers check the range themselves
  Index short_faces = 0;          // faces of fewer than three vertices: dropped as degenerate
  // Whether vertex i is the file's vertex i, so messages can name it; assimp renumbers.
  bool file_vertex_numbers = true;
  std::vector<std::string> warnings;
};

/// What is wrong with a file, without the path: load_mesh turns it into Error(kInput).
class ReadFailure : public std::runtime_error {
 public:
  explicit ReadFailure(const std::string& reason) : std::runtime_error(reason) {}
};

/// `data` is the whole file. Throw ReadFailure.
RawMesh read_ply(std::string_view data);
RawMesh read_off(std::string_view data);

/// Whether `data` starts with an OFF header keyword ("OFF", "COFF", "NOFF", "STCNOFF", ...).
bool looks_like_off(std::string_view data);

/// Writes `bytes` to `path`, replacing it; Error(kEnvironment) naming the path on failure.
void write_file(const std::string& path, const std::string& bytes);

/// Shortest text that reads back to exactly `v` ("nan", "inf" for those).
std::string format_double(double v);
/// A token from a file for a message: clipped, with unprintable bytes shown as '?'.
std::string quote_token(std::string_view token);

}  // namespace sprayplan::io
