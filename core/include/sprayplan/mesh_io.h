#pragma once
// Reading workpieces and writing meshes (SPEC §1, §6, §7).
//
// load_mesh reads STL, OBJ, glTF 2 / GLB and the other formats assimp knows through assimp, and
// PLY and OFF with its own readers: PLY because assimp does not expose custom vertex properties
// such as `target_mm`, OFF because assimp 5.2.5's OFF reader silently clamps out-of-range vertex
// indices, drops faces of more than 9 vertices and reads coordinates as float. Whatever the
// reader, the same processing follows (weld, drop degenerate and unreferenced, scale, flip), so a
// part loads the same from every format.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "sprayplan/mesh.h"

namespace sprayplan {

struct MeshLoadOptions {
  double unit_scale = 1.0;  // multiplies coordinates after loading (--unit-scale): file units -> mm
  bool flip = false;        // reverse winding: coat the other side (--flip)
  /// False with a one-line reason naming the bad field in *error (when error is not null).
  bool validate(std::string* error) const;
};

struct MeshLoadReport {
  std::string format;              // "stl", "obj", "ply", "off", "gltf", "glb", or another extension assimp read
  Index input_vertices = 0;        // as read: for assimp formats after its de-indexing (STL: 3 a triangle)
  Index input_triangles = 0;       // as read, polygons counted as their fan triangles
  Index welded_vertices = 0;       // vertices merged into others by welding identical positions
  Index dropped_degenerate = 0;    // triangles with a repeated index (after welding) or zero area
  Index dropped_unreferenced = 0;  // welded vertices no kept triangle uses
  Index non_manifold_edges = 0, boundary_edges = 0, boundary_loops = 0, inconsistently_oriented_edges = 0;
  Eigen::AlignedBox3d bounds_mm;      // of the mesh as returned (after unit_scale)
  bool has_target = false;            // the file gave a per-vertex `target_mm`
  std::vector<std::string> warnings;  // one line each: units look wrong, non-manifold edges, ...
};

/// Triangles whose area is at most this fraction of the squared bounding-box diagonal count as
/// zero-area and are dropped: the scale-free "zero" of coordinates that went through float.
inline constexpr double kDegenerateAreaFraction = 1e-12;

/// Loads a workpiece as mm (SPEC §1). Vertices with exactly equal positions are welded (in order
/// of first appearance, `target_mm` averaged), degenerate triangles and then unreferenced vertices
/// are dropped, coordinates are multiplied by unit_scale and, with flip, every winding reversed.
/// `target_mm` is in mm whatever the file's units and is not scaled; it must be finite and > 0.
/// Throws Error(kInput) with one line "cannot read workpiece 'PATH': WHAT" for a missing,
/// unreadable, empty, truncated or invalid file, a mesh without triangles, a non-finite coordinate
/// (also after unit_scale), a vertex farther outside the rest of the part than 10 times its size
/// (a corrupt coordinate; meshes of 200 vertices or more) or an out-of-range index (also where
/// assimp would drop the face); Error(kUsage) when the options do not validate. Warns when the
/// part's largest extent is under 20 mm, naming the --units that would make it plausible.
Mesh load_mesh(const std::string& path, const MeshLoadOptions& options = {}, MeshLoadReport* report = nullptr);

/// One double per vertex, written as a PLY vertex property of that name.
struct PlyVertexProperty {
  std::string name;
  const Eigen::VectorXd* values;
};

using VertexColors = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct PlyWriteOptions {
  bool binary = true;                    // binary_little_endian; false: ascii
  const VertexColors* colors = nullptr;  // optional red/green/blue per vertex
};

/// Writes a standard PLY: `property double x/y/z` (double so that load_mesh gets the positions back
/// bit for bit), the given properties as double, `target_mm` when mesh.has_target() and no
/// property of that name is given, optional uchar red/green/blue, and the faces as
/// `property list uchar int vertex_indices`. Throws Error(kEnvironment) naming the path when the
/// file cannot be written; std::invalid_argument for properties or colours of the wrong size or
/// with a name PLY cannot hold.
void write_ply(const std::string& path, const Mesh& mesh, const std::vector<PlyVertexProperty>& props = {},
               const PlyWriteOptions& options = {});

/// Binary STL (float32, so positions are rounded; the header does not start with "solid").
/// Throws Error(kEnvironment) when the file cannot be written.
void write_stl(const std::string& path, const Mesh& mesh);

/// Wavefront OBJ with shortest round-trip decimal coordinates. Throws Error(kEnvironment) when
/// the file cannot be written.
void write_obj(const std::string& path, const Mesh& mesh);

namespace detail {
/// Reads `path` through assimp only (any format it knows, PLY included), with the same
/// post-processing steps load_mesh asks of it but none of load_mesh's own checks or welding.
/// For tests that prove the files written here are standard. Throws Error(kInput) on failure.
Mesh read_with_assimp(const std::string& path);
}  // namespace detail

}  // namespace sprayplan
