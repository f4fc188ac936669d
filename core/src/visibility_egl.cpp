// Occlusion by off-screen rendering through EGL (paper §4.2); docs/visibility-egl.md argues the
// method. One batch = one depth-only framebuffer of (atlas/tile)² tiles, one view per tile:
//   1. CPU: per gun, a square view just wide and deep enough for its candidates, and the
//      triangles that can hide one of them, from a uniform grid (llvmpipe transforms and bins
//      every submitted triangle on the submitting thread, so culling is most of the speed).
//   2. GL: the culled triangles' depth into the gun's tile (reversed-Z float depth, so the near
//      plane can sit at a micrometre, with a slope-scaled offset), then all the batch's
//      candidates as points in one draw, each comparing its depth with the 2 × 2 pixel centres
//      around its exact position and storing a verdict in its pair's slot of a shader-storage
//      buffer: visible (all four in front), occluded (none) or ambiguous (an occluder's edge
//      crosses the square).
//   3. One fence and one read-back of the batch's flags; ambiguous pairs are decided exactly on
//      the CPU against the view's culled triangles. Two sets of buffers alternate, so the CPU
//      prepares batch k + 1 while batch k rasterises.
// A backend holds one such renderer (GL context) per thread; they share the triangle grid and
// take guns from one queue.
#include "sprayplan/visibility_egl.h"
#include "sprayplan/stopwatch.h"

#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>

#include <omp.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <initializer_list>
#include <limits>
#include <mutex>
#include <numbers>
#include <sstream>
#include <string_view>
#include <thread>
#include <vector>

#include "sprayplan/error.h"
#include "visibility_egl_context.h"

namespace sprayplan {

bool EglOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (device_index < -1)
    why << "device_index must be -1 (automatic) or a device index >= 0, got " << device_index;
  else if (platform == Platform::kSurfaceless && device_index >= 0)
    why << "device_index selects an EGL device and cannot be used with the surfaceless platform";
  else if (tile_px < 16 || tile_px > 1024)
    why << "tile_px must lie in [16, 1024] pixels, got " << tile_px;
  else if (atlas_px < tile_px || atlas_px > 8192 || atlas_px % tile_px != 0)
    why << "atlas_px must be a multiple of tile_px (" << tile_px << ") in [tile_px, 8192], got " << atlas_px;
  else if (!(max_half_angle_deg > 0 && max_half_angle_deg <= 75))
    why << "max_half_angle_deg must lie in (0, 75] degrees, got " << max_half_angle_deg;
  else if (!(near_mm > 0 && near_mm <= 10))
    why << "near_mm must lie in (0, 10] mm, got " << near_mm;
  else if (!(polygon_offset_factor >= 0 && polygon_offset_factor <= 64))
    why << "polygon_offset_factor must lie in [0, 64], got " << polygon_offset_factor;
  else if (!(polygon_offset_units >= 0 && polygon_offset_units <= 1e6))
    why << "polygon_offset_units must lie in [0, 1e6], got " << polygon_offset_units;
  else if (!(cull_cell_mm == 0 || (cull_cell_mm >= 0.01 && cull_cell_mm <= 1e5)))
    why << "cull_cell_mm must be 0 (automatic) or lie in [0.01, 1e5] mm, got " << cull_cell_mm;
  else if (threads < 0 || threads > 64)
    why << "threads must be 0 (one per OpenMP thread) or lie in [1, 64], got " << threads;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

namespace {


/// Möller–Trumbore in double precision: the hit distance along the unit direction d, or +inf.
double ray_triangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& v0,
                    const Eigen::Vector3d& v1, const Eigen::Vector3d& v2) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d e1 = v1 - v0, e2 = v2 - v0;
  const Eigen::Vector3d p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-300) return kInf;
  const double inv = 1 / det;
  const Eigen::Vector3d t = o - v0;
  const double u = t.dot(p) * inv;
  if (u < 0 || u > 1) return kInf;
  const Eigen::Vector3d q = t.cross(e1);
  const double v = d.dot(q) * inv;
  if (v < 0 || u + v > 1) return kInf;
  const double dist = e2.dot(q) * inv;
  return dist > 0 ? dist : kInf;
}

/// A view's pyramid: apex at the gun, four side planes through it, a far plane across the axis.
struct Frustum {
  Eigen::Vector3d apex, axis;
  std::array<Eigen::Vector3d, 4> side;  // unit inward normals
  std::array<Eigen::Vector3d, 4> far_corners;
  double far_mm = 0;

  /// False only when the ball (centre c, radius r) lies wholly outside.
  bool meets(const Eigen::Vector3d& c, double r) const {
    const Eigen::Vector3d v = c - apex;
    const double along = v.dot(axis);
    if (along > far_mm + r || along < -r) return false;
    for (const Eigen::Vector3d& n : side)
      if (v.dot(n) < -r) return false;
    return true;
  }
};

/// Triangles binned by centroid into a uniform grid over the mesh's box, each with a bounding
/// sphere about its centroid; a triangle sits in exactly one cell, so a query never needs to
/// remove duplicates.
class TriangleGrid {
 public:
  TriangleGrid(const Mesh& mesh, double cell_mm) : mesh_(mesh) {
    const Index nf = mesh.num_faces();
    centre_.resize(static_cast<size_t>(nf));
    radius_.resize(static_cast<size_t>(nf));

    Eigen::AlignedBox3d box;
    double edge_sum = 0;
    for (Index f = 0; f < nf; ++f) {
      const Eigen::Vector3d a = mesh.corner(f, 0), b = mesh.corner(f, 1), c = mesh.corner(f, 2);
      const Eigen::Vector3d m = (a + b + c) / 3;
      centre_[f] = m;
      radius_[f] = std::sqrt(std::max({(a - m).squaredNorm(), (b - m).squaredNorm(), (c - m).squaredNorm()}));
      max_radius_ = std::max(max_radius_, radius_[f]);
      edge_sum += (b - a).norm() + (c - b).norm() + (a - c).norm();
      box.extend(m);
    }
    if (nf == 0) box.extend(Eigen::Vector3d::Zero());
    const Eigen::Vector3d size = box.sizes();
    double h = cell_mm > 0 ? cell_mm : 2 * edge_sum / std::max<double>(1, 3.0 * nf);
    // Keep the dense grid to about 2 million cells whatever the part's extent.
    constexpr double kMaxCells = 2e6;
    auto cells = [&](double s) {
      return (std::floor(size.x() / s) + 1) * (std::floor(size.y() / s) + 1) * (std::floor(size.z() / s) + 1);
    };
    if (!(h > 0)) h = 1;
    while (cells(h) > kMaxCells) h *= 1.25;
    cell_ = h;
    origin_ = box.min();
    for (int k = 0; k < 3; ++k) dims_[k] = static_cast<int>(std::floor(size[k] / h)) + 1;
    begin_.assign(static_cast<size_t>(dims_[0]) * dims_[1] * dims_[2] + 1, 0);
    std::vector<std::int64_t> cell_of(static_cast<size_t>(nf));
    for (Index f = 0; f < nf; ++f) {
      cell_of[f] = linear(clamp_cell(centre_[f]));
      ++begin_[cell_of[f] + 1];
    }
    for (size_t i = 1; i < begin_.size(); ++i) begin_[i] += begin_[i - 1];
    faces_.resize(static_cast<size_t>(nf));
    std::vector<std::int32_t> fill(begin_.begin(), begin_.end() - 1);
    for (Index f = 0; f < nf; ++f) faces_[fill[cell_of[f]]++] = f;
    half_diagonal_ = 0.5 * std::sqrt(3.0) * h;
  }

  /// Appends every face whose bounding sphere meets the frustum. Cells are visited row by
  /// row along x, each row clipped to the frustum's half-spaces first: a long view across a
  /// part spans thousands of cells of its bounding box but few of them lie inside.
  void cull(const Frustum& fr, std::vector<Index>& out) const {
    Eigen::AlignedBox3d box(fr.apex);
    for (const Eigen::Vector3d& c : fr.far_corners) box.extend(c);
    std::array<int, 3> c0, c1;
    if (!cell_range(box.min().array() - max_radius_, box.max().array() + max_radius_, c0, c1)) return;
    const double reach = half_diagonal_ + max_radius_;
    // The half-spaces n·(p − apex) ≥ bound, with `reach` of slack for a cell's contents.
    std::array<Eigen::Vector3d, 6> n;
    std::array<double, 6> bound;
    for (int k = 0; k < 4; ++k) n[k] = fr.side[k], bound[k] = -reach;
    n[4] = fr.axis, bound[4] = -reach;                  // in front of the apex
    n[5] = -fr.axis, bound[5] = -fr.far_mm - reach;     // before the far plane
    for (int z = c0[2]; z <= c1[2]; ++z)
      for (int y = c0[1]; y <= c1[1]; ++y) {
        const double cy = origin_[1] + cell_ * (y + 0.5) - fr.apex[1], cz = origin_[2] + cell_ * (z + 0.5) - fr.apex[2];
        // x (relative to the apex) of the row's cell centres that satisfy every half-space.
        double lo = -std::numeric_limits<double>::infinity(), hi = -lo;
        for (int k = 0; k < 6 && lo <= hi; ++k) {
          const double rest = bound[k] - n[k][1] * cy - n[k][2] * cz;  // need n_x·x ≥ rest
          if (n[k][0] > 1e-12) lo = std::max(lo, rest / n[k][0]);
          else if (n[k][0] < -1e-12) hi = std::min(hi, rest / n[k][0]);
          else if (rest > 0) hi = -std::numeric_limits<double>::infinity();
        }
        if (!(lo <= hi)) continue;
        const double x_lo = (lo + fr.apex[0] - origin_[0]) / cell_ - 0.5, x_hi = (hi + fr.apex[0] - origin_[0]) / cell_ - 0.5;
        const int xa = std::max(c0[0], static_cast<int>(std::ceil(std::max(x_lo, -1.0))));
        const int xb = std::min(c1[0], static_cast<int>(std::floor(std::min(x_hi, 1e9))));
        for (int x = xa; x <= xb; ++x) {
          const std::int64_t cell = linear({x, y, z});
          for (std::int32_t k = begin_[cell]; k < begin_[cell + 1]; ++k)
            if (fr.meets(centre_[faces_[k]], radius_[faces_[k]])) out.push_back(faces_[k]);
        }
      }
  }

  /// True when the segment from o to s crosses a triangle farther than tol_mm from s (SPEC §2),
  /// exactly, in double precision.
  bool occluded(const Eigen::Vector3d& o, const Eigen::Vector3d& s, double tol_mm) const {
    const double len = (s - o).norm();
    if (!(len > tol_mm)) return false;
    const Eigen::Vector3d d = (s - o) / len;
    Eigen::Vector3d lo = o.cwiseMin(s), hi = o.cwiseMax(s);
    lo.array() -= max_radius_;
    hi.array() += max_radius_;
    std::array<int, 3> c0, c1;
    if (!cell_range(lo, hi, c0, c1)) return false;
    for (int z = c0[2]; z <= c1[2]; ++z)
      for (int y = c0[1]; y <= c1[1]; ++y)
        for (int x = c0[0]; x <= c1[0]; ++x) {
          const std::int64_t cell = linear({x, y, z});
          for (std::int32_t k = begin_[cell]; k < begin_[cell + 1]; ++k) {
            const Index f = faces_[k];
            if (blocks(f, o, d, len - tol_mm)) return true;
          }
        }
    return false;
  }

  /// The same test against a list of faces (a view's culled triangles, which hold every face
  /// that can cross a segment from the gun to a sample inside the view).
  bool occluded(const Eigen::Vector3d& o, const Eigen::Vector3d& s, double tol_mm, const Index* faces,
                std::size_t count) const {
    const double len = (s - o).norm();
    if (!(len > tol_mm)) return false;
    const Eigen::Vector3d d = (s - o) / len;
    for (std::size_t k = 0; k < count; ++k)
      if (blocks(faces[k], o, d, len - tol_mm)) return true;
    return false;
  }

  Index corner(Index f, int c) const { return mesh_.faces(f, c); }
  const Eigen::Vector3d& centre(Index f) const { return centre_[f]; }
  double radius(Index f) const { return radius_[f]; }

 private:
  std::array<int, 3> clamp_cell(const Eigen::Vector3d& p) const {
    std::array<int, 3> c;
    for (int k = 0; k < 3; ++k)
      c[k] = std::clamp(static_cast<int>(std::floor((p[k] - origin_[k]) / cell_)), 0, dims_[k] - 1);
    return c;
  }
  /// The cells overlapping [lo, hi]; false when none does.
  bool cell_range(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::array<int, 3>& c0,
                  std::array<int, 3>& c1) const {
    for (int k = 0; k < 3; ++k) {
      const double a = std::floor((lo[k] - origin_[k]) / cell_), b = std::floor((hi[k] - origin_[k]) / cell_);
      if (b < 0 || a > dims_[k] - 1 || !(a <= b)) return false;
      c0[k] = static_cast<int>(std::max(0.0, a));
      c1[k] = static_cast<int>(std::min<double>(dims_[k] - 1, b));
    }
    return true;
  }
  std::int64_t linear(const std::array<int, 3>& c) const {
    return (static_cast<std::int64_t>(c[2]) * dims_[1] + c[1]) * dims_[0] + c[0];
  }

  /// Face f crosses the ray o + t·d for some t in (0, t_max).
  bool blocks(Index f, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_max) const {
    // The bounding sphere first: most faces miss the ray's line by far.
    const Eigen::Vector3d w = centre_[f] - o;
    const double along = w.dot(d);
    if (along < -radius_[f] || along > t_max + radius_[f] || (w - along * d).squaredNorm() > radius_[f] * radius_[f])
      return false;
    return ray_triangle(o, d, mesh_.corner(f, 0), mesh_.corner(f, 1), mesh_.corner(f, 2)) < t_max;
  }

  const Mesh& mesh_;
  std::vector<Eigen::Vector3d> centre_;
  std::vector<double> radius_;
  double max_radius_ = 0, cell_ = 1, half_diagonal_ = 0;
  Eigen::Vector3d origin_;
  std::array<int, 3> dims_{1, 1, 1};
  std::vector<std::int32_t> begin_;  // CSR over cells
  std::vector<Index> faces_;
};

// ---- GL helpers ------------------------------------------------------------------------------

// Per-view data, one entry a view of the batch, shared by both passes (std430; GpuView below is
// its C++ twin). Each view renders in its own clip space; `atlas` maps that into its tile of the
// whole framebuffer, so a batch needs no viewport changes: x_atlas = x·scale + w·centre.
constexpr const char* kViewBlock = R"(
struct ViewData {
  mat4 view_proj;  // world -> the view's own clip space
  vec4 gun;        // xyz: the gun's position, mm
  vec4 atlas;      // xy: the tile's centre in the atlas' NDC, z: tile / atlas side
  ivec4 tile;      // first and last pixel of the tile: x0, y0, x1, y1
};
layout(std430, binding = 3) readonly buffer Views { ViewData view[]; };
vec4 to_atlas(ViewData v, vec4 c) { return vec4(c.xy * v.atlas.z + c.w * v.atlas.xy, c.zw); }
)";

// One draw a view, with the viewport on its tile: the frustum's own clipping keeps the triangles
// inside. (One multi-draw a batch, with clip distances for the tiles, measured slower on
// llvmpipe: user clip planes take its vertex pipeline off the fast path.)
constexpr const char* kMeshVertex = R"(
layout(location = 0) in vec3 position;
uniform int view_index;
void main() { gl_Position = view[view_index].view_proj * vec4(position, 1.0); }
)";

// Depth only: no colour attachment, nothing to write.
constexpr const char* kMeshFragment = R"(
void main() {}
)";

// Vertex pulling, all of a batch's points in one draw: gl_VertexID is the pair's index in the
// batch, which names its sample, its view and the flag to set. The point moves the hit tolerance
// towards the gun, so an occluder within the tolerance in front of the sample does not count
// (SPEC §2). A point outside its own tile (it cannot be, by the views' margins, unless float
// rounding says otherwise) is sent out of the clip volume: no fragment, and the CPU decides.
constexpr const char* kPointVertex = R"(
layout(std430, binding = 0) readonly buffer SamplePositions { vec4 sample_position[]; };
layout(std430, binding = 1) readonly buffer Pairs { uvec2 pair_sample_view[]; };
uniform float tolerance_mm;
flat out int pair;
flat out ivec4 tile;
flat out vec2 window;  // the point's exact position in the atlas, pixels
void main() {
  uvec2 sv = pair_sample_view[gl_VertexID];
  ViewData v = view[sv.y];
  vec3 s = sample_position[sv.x].xyz;
  vec3 to_gun = v.gun.xyz - s;
  float len = length(to_gun);
  if (len > 0.0) s += to_gun * (min(tolerance_mm, len) / len);
  vec4 c = v.view_proj * vec4(s, 1.0);
  gl_Position = abs(c.x) <= c.w && abs(c.y) <= c.w ? to_atlas(v, c) : vec4(2.0, 2.0, 2.0, 1.0);
  pair = gl_VertexID;
  tile = v.tile;
  window = vec2(v.tile.xy) + (c.xy / c.w * 0.5 + 0.5) * vec2(v.tile.zw - v.tile.xy + 1);
}
)";

// Reversed Z: nearer is greater. The four pixel centres around the point's exact position
// stand for it: all four in front of the occluders is visible, none is occluded, a mix means an
// occluder's edge crosses the square they span (a line through that square always separates
// its corners, so no edge between the point and its centres goes unnoticed) and the CPU
// decides. Flags: 0 no fragment (the CPU decides), 1 visible, 2 occluded, 3 ambiguous.
constexpr const char* kPointFragment = R"(
layout(binding = 0) uniform sampler2D depth;
layout(std430, binding = 2) writeonly buffer Flags { uint flag[]; };
flat in int pair;
flat in ivec4 tile;
flat in vec2 window;
void main() {
  ivec2 c = ivec2(floor(window - 0.5));
  float z = gl_FragCoord.z;
  int in_front = 0;
  for (int dy = 0; dy <= 1; ++dy)
    for (int dx = 0; dx <= 1; ++dx)
      if (z > texelFetch(depth, clamp(c + ivec2(dx, dy), tile.xy, tile.zw), 0).r) ++in_front;
  flag[pair] = in_front == 4 ? 1u : (in_front == 0 ? 2u : 3u);
}
)";

struct GpuView {
  float view_proj[16];  // column-major
  float gun[4];
  float atlas[4];
  std::int32_t tile[4];
};
static_assert(sizeof(GpuView) == 112, "GpuView must match ViewData's std430 layout");

/// Compiles `header` (the #version line and whatever must follow it), then `sources` in order.
GLuint compile(GLenum type, const std::string& header, std::initializer_list<const char*> sources, const char* what) {
  const GLuint s = glCreateShader(type);
  std::vector<const char*> parts{header.c_str()};
  parts.insert(parts.end(), sources.begin(), sources.end());
  glShaderSource(s, static_cast<GLsizei>(parts.size()), parts.data(), nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[512] = {};
    glGetShaderInfoLog(s, sizeof log - 1, nullptr, log);
    glDeleteShader(s);
    std::string line(log);
    line = line.substr(0, line.find('\n'));
    throw environment_error(std::string("EGL visibility: the driver rejected the ") + what + " shader: " + line);
  }
  return s;
}

GLuint link(const std::string& header, std::initializer_list<const char*> vs, std::initializer_list<const char*> fs,
            const char* what) {
  const GLuint v = compile(GL_VERTEX_SHADER, header, vs, what);
  GLuint f;
  try {
    f = compile(GL_FRAGMENT_SHADER, header, fs, what);
  } catch (...) {
    glDeleteShader(v);
    throw;
  }
  const GLuint p = glCreateProgram();
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  glDeleteShader(v);  // flagged; freed with the program
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[512] = {};
    glGetProgramInfoLog(p, sizeof log - 1, nullptr, log);
    glDeleteProgram(p);
    std::string line(log);
    line = line.substr(0, line.find('\n'));
    throw environment_error(std::string("EGL visibility: the driver cannot link the ") + what + " program: " + line);
  }
  return p;
}

std::string gl_error_name(GLenum e) {
  switch (e) {
    case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
    default: return "GL error " + std::to_string(e);
  }
}

void check_gl(const char* where) {
  const GLenum e = glGetError();
  if (e == GL_NO_ERROR) return;
  while (glGetError() != GL_NO_ERROR) {
  }
  throw environment_error(std::string("EGL visibility: ") + gl_error_name(e) + " " + where);
}

/// A buffer object that keeps its storage and grows (by half again) only when a batch needs
/// more than it has: allocations stop once the largest batch has been seen.
struct GrowingBuffer {
  GLuint id = 0;
  size_t capacity = 0;  // bytes
  void reserve(GLenum target, size_t bytes) {
    glBindBuffer(target, id);
    if (bytes <= capacity) return;
    capacity = std::max(bytes, capacity + capacity / 2);
    glBufferData(target, static_cast<GLsizeiptr>(capacity), nullptr, GL_DYNAMIC_DRAW);
  }
  void upload(GLenum target, const void* data, size_t bytes) {
    reserve(target, bytes);
    if (bytes) glBufferSubData(target, 0, static_cast<GLsizeiptr>(bytes), data);
  }
};

struct View {
  Index gun_index;
  GpuView gpu;
  std::int64_t face_first, face_count;  // in Slot::faces (and ×3 in Slot::index_data)
  std::int64_t pair_first, pair_count;
};

/// One in-flight batch: its own framebuffer and buffers, so the next one can be built meanwhile.
struct Slot {
  GLuint fbo = 0, depth = 0, mesh_vao = 0;  // depth: a DEPTH32F texture
  GrowingBuffer indices, pairs, flags, views_buffer;
  GLsync fence = nullptr;
  std::vector<View> views;
  std::vector<Index> faces;  // each view's culled faces
  std::vector<std::uint32_t> index_data;
  std::vector<std::uint32_t> pair_sample;  // per rendered pair of the batch: its sample
  std::vector<std::int64_t> pair_global;   // ... its index in the caller's candidates
  std::vector<std::uint32_t> pair_data;    // (sample, view) per pair, for the GPU
  std::vector<GpuView> gpu_views;
  std::vector<std::uint32_t> flag_data;
};

/// One GL context with its programs, buffers and two batch slots; renders the views of the
/// guns it takes from a shared cursor. Used by one thread at a time.
class Renderer {
 public:
  Renderer(const Mesh& mesh, const TriangleGrid& grid, const EglOptions& o)
      : options_(o), context_(o), mesh_(mesh), grid_(grid) {
    egl::Context::Current current(context_);
    try {
      create_gl_objects();
    } catch (...) {
      destroy_gl_objects();
      throw;
    }
  }

  ~Renderer() {
    try {
      egl::Context::Current current(context_);
      destroy_gl_objects();
    } catch (...) {
      // The context goes anyway (eglDestroyContext in ~Context frees its objects with it).
    }
  }
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const egl::Context& context() const { return context_; }
  const EglStats& stats() const { return stats_; }

  /// Decides the candidates of the guns it takes from `next_gun` until none is left, writing
  /// visible[p] for their pairs only (so renderers on other threads never touch the same bytes).
  void run(const Points& g, const Points& axes, const Points& sp, const PairSet& cand, double tol,
           std::vector<std::uint8_t>& visible, std::atomic<Index>& next_gun) {
    const auto t0 = Clock::now();
    stats_ = {};
    egl::Context::Current current(context_);
    upload_samples(sp);
    tolerance_mm_ = tol;
    next_gun_ = &next_gun;
    exhausted_ = false;
    int active = 0;
    Slot* in_flight = nullptr;
    for (;;) {
      Slot& slot = slots_[active];
      const auto tc = Clock::now();
      prepare(slot, g, axes, sp, cand, tol, visible);
      stats_.cull_seconds += seconds_since(tc);
      if (!slot.views.empty()) submit(slot);
      if (in_flight) collect(*in_flight, g, sp, tol, visible);
      in_flight = slot.views.empty() ? nullptr : &slot;
      if (exhausted_) break;
      active ^= 1;
    }
    if (in_flight) collect(*in_flight, g, sp, tol, visible);
    check_gl("after rendering");
    stats_.seconds = seconds_since(t0);
  }

 private:
  void create_gl_objects() {
    GLint major = 0, minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    if (major * 10 + minor < 45 && !has_gl_extension("GL_ARB_clip_control"))
      throw environment_error("EGL visibility: " + context_.description() + " lacks GL_ARB_clip_control (OpenGL 4.5)");
    const std::string header = "#version 430 core\n";
    mesh_program_ = link(header, {kViewBlock, kMeshVertex}, {kMeshFragment}, "mesh depth");
    point_program_ = link(header, {kViewBlock, kPointVertex}, {kPointFragment}, "sample point");
    loc_mesh_view_index_ = glGetUniformLocation(mesh_program_, "view_index");
    loc_point_tolerance_ = glGetUniformLocation(point_program_, "tolerance_mm");
    GLint blocks = 0;
    glGetIntegerv(GL_MAX_FRAGMENT_SHADER_STORAGE_BLOCKS, &blocks);
    if (blocks < 1) throw environment_error("EGL visibility: " + context_.description() + " allows no storage buffer in fragment shaders");
    GLint max_size = 0;
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
    if (max_size < options_.atlas_px)
      throw environment_error("EGL visibility: atlas_px " + std::to_string(options_.atlas_px) +
                              " exceeds the renderer's maximum texture size " + std::to_string(max_size));

    // The mesh: float positions, relative to nothing in particular — parts are below a few
    // metres, where float keeps about 1e-4 mm.
    std::vector<float> v(static_cast<size_t>(mesh_.num_vertices()) * 3);
    for (Index i = 0; i < mesh_.num_vertices(); ++i)
      for (int c = 0; c < 3; ++c) v[3 * static_cast<size_t>(i) + c] = static_cast<float>(mesh_.vertices(i, c));
    glGenBuffers(1, &vertex_buffer_);
    glBindBuffer(GL_ARRAY_BUFFER, vertex_buffer_);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(std::max<size_t>(4, v.size() * sizeof(float))),
                 v.empty() ? nullptr : v.data(), GL_STATIC_DRAW);
    glGenVertexArrays(1, &point_vao_);
    glGenBuffers(1, &samples_.id);
    // The point pass reads the depth as a texture, so it renders into a framebuffer without
    // attachments (reading an attached texture would be a feedback loop).
    glGenFramebuffers(1, &point_fbo_);
    glBindFramebuffer(GL_FRAMEBUFFER, point_fbo_);
    glFramebufferParameteri(GL_FRAMEBUFFER, GL_FRAMEBUFFER_DEFAULT_WIDTH, options_.atlas_px);
    glFramebufferParameteri(GL_FRAMEBUFFER, GL_FRAMEBUFFER_DEFAULT_HEIGHT, options_.atlas_px);
    if (const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER); status != GL_FRAMEBUFFER_COMPLETE)
      throw environment_error("EGL visibility: attachment-less framebuffer incomplete (status " + std::to_string(status) + ")");
    for (Slot& s : slots_) {
      glGenVertexArrays(1, &s.mesh_vao);
      glBindVertexArray(s.mesh_vao);
      glBindBuffer(GL_ARRAY_BUFFER, vertex_buffer_);
      glEnableVertexAttribArray(0);
      glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
      glGenBuffers(1, &s.indices.id);
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, s.indices.id);  // recorded in the VAO
      glBindVertexArray(0);
      glGenBuffers(1, &s.pairs.id);
      glGenBuffers(1, &s.flags.id);
      glGenBuffers(1, &s.views_buffer.id);
      glGenTextures(1, &s.depth);
      glBindTexture(GL_TEXTURE_2D, s.depth);
      glTexStorage2D(GL_TEXTURE_2D, 1, GL_DEPTH_COMPONENT32F, options_.atlas_px, options_.atlas_px);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_NONE);
      glGenFramebuffers(1, &s.fbo);
      glBindFramebuffer(GL_FRAMEBUFFER, s.fbo);
      glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, s.depth, 0);
      glDrawBuffer(GL_NONE);
      glReadBuffer(GL_NONE);
      if (const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER); status != GL_FRAMEBUFFER_COMPLETE)
        throw environment_error("EGL visibility: depth-only framebuffer incomplete (status " + std::to_string(status) + ")");
    }
    glBindTexture(GL_TEXTURE_2D, 0);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    // Reversed Z into [0, 1] with a float depth buffer: relative depth precision is then about
    // 1e-7 at every distance, so the near plane can sit at a micrometre (a gun that has just
    // crossed a wall must see that wall) and the constant bias stays a few micrometres.
    glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
    glEnable(GL_DEPTH_TEST);
    glDisable(GL_CULL_FACE);  // back faces occlude as much as front faces
    glDisable(GL_MULTISAMPLE);
    glDisable(GL_DITHER);
    // Negative: with reversed Z, "farther" is smaller.
    glPolygonOffset(-static_cast<GLfloat>(options_.polygon_offset_factor), -static_cast<GLfloat>(options_.polygon_offset_units));
    glPointSize(1);
    check_gl("while creating the renderer");
  }

  static bool has_gl_extension(const char* name) {
    GLint n = 0;
    glGetIntegerv(GL_NUM_EXTENSIONS, &n);
    for (GLint i = 0; i < n; ++i)
      if (const auto* e = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i))); e && std::string_view(e) == name)
        return true;
    return false;
  }

  void destroy_gl_objects() {
    for (Slot& s : slots_) {
      if (s.fence) glDeleteSync(s.fence);
      s.fence = nullptr;
      glDeleteFramebuffers(1, &s.fbo);
      glDeleteTextures(1, &s.depth);
      glDeleteVertexArrays(1, &s.mesh_vao);
      glDeleteBuffers(1, &s.indices.id);
      glDeleteBuffers(1, &s.pairs.id);
      glDeleteBuffers(1, &s.flags.id);
      glDeleteBuffers(1, &s.views_buffer.id);
      s = Slot{};
    }
    glDeleteFramebuffers(1, &point_fbo_);
    glDeleteVertexArrays(1, &point_vao_);
    glDeleteBuffers(1, &samples_.id);
    glDeleteBuffers(1, &vertex_buffer_);
    glDeleteProgram(mesh_program_);
    glDeleteProgram(point_program_);
    point_fbo_ = point_vao_ = vertex_buffer_ = mesh_program_ = point_program_ = 0;
    samples_ = {};
  }

  void upload_samples(const Points& sp) {
    sample_data_.resize(static_cast<size_t>(sp.rows()) * 4);
    for (Index i = 0; i < sp.rows(); ++i) {
      for (int c = 0; c < 3; ++c) sample_data_[4 * static_cast<size_t>(i) + c] = static_cast<float>(sp(i, c));
      sample_data_[4 * static_cast<size_t>(i) + 3] = 1;
    }
    samples_.upload(GL_SHADER_STORAGE_BUFFER, sample_data_.data(), std::max<size_t>(16, sample_data_.size() * sizeof(float)));
  }

  /// Fills `slot` with the next guns' views until the atlas is full or the guns run out; pairs
  /// a view cannot hold are decided here on the CPU.
  void prepare(Slot& slot, const Points& g, const Points& axes, const Points& sp, const PairSet& cand, double tol,
               std::vector<std::uint8_t>& visible) {
    slot.views.clear();
    slot.faces.clear();
    slot.index_data.clear();
    slot.pair_sample.clear();
    slot.pair_global.clear();
    const int tiles = options_.atlas_px / options_.tile_px;
    const double tile = options_.tile_px;
    // A view's half-width covers its widest candidate plus two pixels on either side, so that
    // the 3 × 3 neighbourhood of every point stays inside its own tile.
    const double margin = tile / (tile - 4);
    const double tan_cap = std::tan(options_.max_half_angle_deg * std::numbers::pi / 180) / margin;
    const double near = options_.near_mm, min_depth = 4 * near;
    while (static_cast<int>(slot.views.size()) < tiles * tiles) {
      const Index j = next_gun_->fetch_add(1, std::memory_order_relaxed);
      if (j >= cand.num_guns()) {
        exhausted_ = true;
        break;
      }
      const std::int64_t p0 = cand.offsets[j], p1 = cand.offsets[j + 1];
      if (p0 == p1) continue;
      const Eigen::Vector3d gun = g.row(j).transpose();
      Eigen::Vector3d a = axes.row(j).transpose();
      const double an = a.norm();
      const bool axis_ok = an > 0 && std::isfinite(an);
      if (axis_ok) a /= an;
      // Any basis across the axis: the view is fitted to the candidates below, whatever its roll.
      const Eigen::Vector3d u = a.unitOrthogonal(), w = a.cross(u);
      const std::int64_t first = static_cast<std::int64_t>(slot.pair_sample.size());
      double max_depth = 0;
      eye_.clear();
      // The candidates' extent in the image plane at unit depth (tangents across the axis).
      double lo_x = std::numeric_limits<double>::infinity(), hi_x = -lo_x, lo_y = lo_x, hi_y = -lo_x;
      for (std::int64_t p = p0; p < p1; ++p) {
        const Index i = cand.samples[p];
        const Eigen::Vector3d r = sp.row(i).transpose() - gun;
        if (!(r.norm() > tol)) {  // as the ray casters: a sample at the gun is visible
          visible[p] = 1;
          continue;
        }
        const double z = r.dot(a), x = r.dot(u), y = r.dot(w);
        if (!axis_ok || !(z >= min_depth) || std::max(std::abs(x), std::abs(y)) > tan_cap * z) {
          visible[p] = grid_.occluded(gun, sp.row(i).transpose(), tol) ? 0 : 1;
          ++stats_.pairs_outside_view;
          continue;
        }
        lo_x = std::min(lo_x, x / z);
        hi_x = std::max(hi_x, x / z);
        lo_y = std::min(lo_y, y / z);
        hi_y = std::max(hi_y, y / z);
        max_depth = std::max(max_depth, z);
        eye_.push_back({x / z, y / z, z});
        slot.pair_sample.push_back(static_cast<std::uint32_t>(i));
        slot.pair_global.push_back(p);
      }
      const std::int64_t count = static_cast<std::int64_t>(slot.pair_sample.size()) - first;
      if (count == 0) continue;
      // A square view (square pixels) around the candidates, off the axis where they are, two
      // pixels wider on every side. The smallest width keeps a single candidate well inside.
      const double cx = 0.5 * (lo_x + hi_x), cy = 0.5 * (lo_y + hi_y);
      const double half = std::max(0.5 * std::max(hi_x - lo_x, hi_y - lo_y), 1e-3) * margin;
      // Occluders behind the deepest candidate cannot hide it: cull there. Reversed Z with an
      // infinite far plane clips nothing behind, so float rounding cannot lose a sample.
      const double far = max_depth * 1.01 + 1;
      View view;
      view.gun_index = j;
      const int k = static_cast<int>(slot.views.size());
      const int tile_x = (k % tiles) * options_.tile_px, tile_y = (k / tiles) * options_.tile_px;
      view.gpu.atlas[0] = static_cast<float>((2.0 * tile_x + tile) / options_.atlas_px - 1);
      view.gpu.atlas[1] = static_cast<float>((2.0 * tile_y + tile) / options_.atlas_px - 1);
      view.gpu.atlas[2] = static_cast<float>(tile / options_.atlas_px);
      view.gpu.atlas[3] = 0;
      view.gpu.tile[0] = tile_x;
      view.gpu.tile[1] = tile_y;
      view.gpu.tile[2] = tile_x + options_.tile_px - 1;
      view.gpu.tile[3] = tile_y + options_.tile_px - 1;
      // P·V with eye z along the spray axis: x_c = (x − cx·z)/half, y_c = (y − cy·z)/half,
      // z_c = near, w_c = z; so depth = near/z, 1 at the near plane and falling towards 0 far
      // away. In double, rounded once.
      const Eigen::Vector3d ex = (u - cx * a) / half, ey = (w - cy * a) / half;
      Eigen::Matrix4d m;
      m.row(0) << ex.transpose(), -ex.dot(gun);
      m.row(1) << ey.transpose(), -ey.dot(gun);
      m.row(2) << 0, 0, 0, near;
      m.row(3) << a.transpose(), -a.dot(gun);
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) view.gpu.view_proj[4 * c + r] = static_cast<float>(m(r, c));
      for (int c = 0; c < 3; ++c) view.gpu.gun[c] = static_cast<float>(gun[c]);
      view.gpu.gun[3] = 1;
      Frustum fr;
      fr.apex = gun;
      fr.axis = a;
      fr.far_mm = far;
      fr.side = {(u - (cx - half) * a).normalized(), ((cx + half) * a - u).normalized(),
                 (w - (cy - half) * a).normalized(), ((cy + half) * a - w).normalized()};
      for (int c = 0; c < 4; ++c)
        fr.far_corners[c] = gun + far * (a + (c & 1 ? cx + half : cx - half) * u + (c & 2 ? cy + half : cy - half) * w);
      view.face_first = static_cast<std::int64_t>(slot.faces.size());
      grid_.cull(fr, slot.faces);
      drop_hidden_faces(gun, a, u, w, cx, cy, half, slot.faces, static_cast<size_t>(view.face_first));
      view.face_count = static_cast<std::int64_t>(slot.faces.size()) - view.face_first;
      view.pair_first = first;
      view.pair_count = count;
      slot.views.push_back(view);
      stats_.triangles_drawn += view.face_count;
      stats_.pairs_rendered += count;
    }
    slot.index_data.resize(3 * slot.faces.size());
    for (size_t k = 0; k < slot.faces.size(); ++k)
      for (int c = 0; c < 3; ++c) slot.index_data[3 * k + c] = static_cast<std::uint32_t>(grid_.corner(slot.faces[k], c));
  }

  /// Removes from faces[first..] the faces that lie behind every candidate near them in the
  /// image: they can hide nothing. The image is split into kDepthCells² cells holding the
  /// deepest candidate of the cell and its eight neighbours (the points read the depth a pixel
  /// around them); a face goes when the near side of its bounding ball is deeper than every
  /// cell its projection may touch. Views that reach candidates far away (across a channel,
  /// or past a part's edge down to a flange) lose most of their triangles this way: only the
  /// cells around those candidates go deep. (Testing also which side of each face's plane the
  /// candidates lie on removed only 5 % more faces on the B-pillar at twice the cost: most of
  /// what stays really is in front of occluded candidates.)
  void drop_hidden_faces(const Eigen::Vector3d& gun, const Eigen::Vector3d& a, const Eigen::Vector3d& u,
                         const Eigen::Vector3d& w, double cx, double cy, double half, std::vector<Index>& faces,
                         size_t first) {
    constexpr int n = kDepthCells;
    const double to_cell = n / (2 * half);  // tangent units -> cells
    auto cell_x = [&](double t) { return static_cast<int>(std::floor((t - cx + half) * to_cell)); };
    auto cell_y = [&](double t) { return static_cast<int>(std::floor((t - cy + half) * to_cell)); };
    deepest_.fill(0);
    for (const EyeSample& e : eye_) {
      const int ix = std::clamp(cell_x(e.tx), 0, n - 1), iy = std::clamp(cell_y(e.ty), 0, n - 1);
      for (int y = std::max(0, iy - 1); y <= std::min(n - 1, iy + 1); ++y)
        for (int x = std::max(0, ix - 1); x <= std::min(n - 1, ix + 1); ++x)
          deepest_[y * n + x] = std::max(deepest_[y * n + x], static_cast<float>(e.z));
    }
    size_t keep = first;
    for (size_t k = first; k < faces.size(); ++k) {
      const Index f = faces[k];
      const Eigen::Vector3d v = grid_.centre(f) - gun;
      const double r = grid_.radius(f), z = v.dot(a), z0 = z - r;
      bool needed = true;
      if (z0 > 0) {
        // The ball's projection lies within these tangent bounds (extremes at depth z ± r).
        const double x = v.dot(u), y = v.dot(w), i0 = 1 / z0, i1 = 1 / (z + r);
        const int x0 = std::max(0, cell_x(std::min((x - r) * i0, (x - r) * i1)));
        const int x1 = std::min(n - 1, cell_x(std::max((x + r) * i0, (x + r) * i1)));
        const int y0 = std::max(0, cell_y(std::min((y - r) * i0, (y - r) * i1)));
        const int y1 = std::min(n - 1, cell_y(std::max((y + r) * i0, (y + r) * i1)));
        float reach = 0;
        for (int yy = y0; yy <= y1; ++yy)
          for (int xx = x0; xx <= x1; ++xx) reach = std::max(reach, deepest_[yy * n + xx]);
        needed = z0 < reach;
      }
      if (needed) faces[keep++] = f;
    }
    faces.resize(keep);
  }

  void submit(Slot& slot) {
    const auto t0 = Clock::now();
    ++stats_.batches;
    stats_.views += static_cast<std::int64_t>(slot.views.size());
    const size_t pairs = slot.pair_sample.size();
    slot.gpu_views.clear();
    slot.pair_data.resize(2 * pairs);
    for (size_t k = 0; k < slot.views.size(); ++k) {
      const View& v = slot.views[k];
      slot.gpu_views.push_back(v.gpu);
      for (std::int64_t q = v.pair_first; q < v.pair_first + v.pair_count; ++q) {
        slot.pair_data[2 * q] = slot.pair_sample[q];
        slot.pair_data[2 * q + 1] = static_cast<std::uint32_t>(k);
      }
    }
    glBindVertexArray(slot.mesh_vao);
    slot.indices.upload(GL_ELEMENT_ARRAY_BUFFER, slot.index_data.data(), slot.index_data.size() * sizeof(std::uint32_t));
    slot.views_buffer.upload(GL_SHADER_STORAGE_BUFFER, slot.gpu_views.data(), slot.gpu_views.size() * sizeof(GpuView));
    slot.pairs.upload(GL_SHADER_STORAGE_BUFFER, slot.pair_data.data(), slot.pair_data.size() * sizeof(std::uint32_t));
    slot.flags.reserve(GL_SHADER_STORAGE_BUFFER, pairs * sizeof(std::uint32_t));
    const GLuint zero = 0;
    glClearBufferSubData(GL_SHADER_STORAGE_BUFFER, GL_R32UI, 0, static_cast<GLsizeiptr>(pairs * sizeof(std::uint32_t)),
                         GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, samples_.id);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, slot.pairs.id);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, slot.flags.id);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, slot.views_buffer.id);

    // One clear for the whole atlas (a clear per view would be a scissored quad each).
    glBindFramebuffer(GL_FRAMEBUFFER, slot.fbo);
    glViewport(0, 0, options_.atlas_px, options_.atlas_px);
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
    glClearDepth(0.0);
    glClear(GL_DEPTH_BUFFER_BIT);

    // Pass 1: every view's triangles into its tile, offset back by their slope.
    glUseProgram(mesh_program_);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glDepthFunc(GL_GREATER);
    for (size_t k = 0; k < slot.views.size(); ++k) {
      const View& v = slot.views[k];
      if (v.face_count == 0) continue;
      glViewport(v.gpu.tile[0], v.gpu.tile[1], options_.tile_px, options_.tile_px);
      glUniform1i(loc_mesh_view_index_, static_cast<GLint>(k));
      glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(3 * v.face_count), GL_UNSIGNED_INT,
                     reinterpret_cast<const void*>(static_cast<std::uintptr_t>(3 * v.face_first * sizeof(std::uint32_t))));
    }
    glViewport(0, 0, options_.atlas_px, options_.atlas_px);
    glDisable(GL_POLYGON_OFFSET_FILL);

    // Pass 2: all the batch's candidates as points, each reading the depth around it.
    glBindFramebuffer(GL_FRAMEBUFFER, point_fbo_);
    glDisable(GL_DEPTH_TEST);
    glUseProgram(point_program_);
    glUniform1f(loc_point_tolerance_, static_cast<GLfloat>(tolerance_mm_));
    glBindVertexArray(point_vao_);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, slot.depth);
    glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(pairs));
    glBindTexture(GL_TEXTURE_2D, 0);
    glBindVertexArray(0);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    slot.fence = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
    glFlush();  // start rasterising now; the CPU builds the next batch meanwhile
    stats_.submit_seconds += seconds_since(t0);
  }

  void collect(Slot& slot, const Points& g, const Points& sp, double tol, std::vector<std::uint8_t>& visible) {
    auto t0 = Clock::now();
    if (slot.fence) {
      while (glClientWaitSync(slot.fence, GL_SYNC_FLUSH_COMMANDS_BIT, 1'000'000'000) == GL_TIMEOUT_EXPIRED) {
      }
      glDeleteSync(slot.fence);
      slot.fence = nullptr;
    }
    const size_t pairs = slot.pair_sample.size();
    slot.flag_data.resize(pairs);
    glBindBuffer(GL_SHADER_STORAGE_BUFFER, slot.flags.id);
    if (pairs)
      glGetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, static_cast<GLsizeiptr>(pairs * sizeof(std::uint32_t)),
                         slot.flag_data.data());
    stats_.wait_seconds += seconds_since(t0);
    t0 = Clock::now();
    for (const View& v : slot.views) {
      const Eigen::Vector3d gun = g.row(v.gun_index).transpose();
      for (std::int64_t k = v.pair_first; k < v.pair_first + v.pair_count; ++k) {
        const std::uint32_t f = slot.flag_data[k];
        if (f == 1 || f == 2) {
          visible[slot.pair_global[k]] = f == 1 ? 1 : 0;
          continue;
        }
        // An occluder edge near the point (or no fragment at all): decide exactly.
        ++stats_.pairs_refined;
        visible[slot.pair_global[k]] =
            grid_.occluded(gun, sp.row(slot.pair_sample[k]).transpose(), tol, slot.faces.data() + v.face_first,
                           static_cast<size_t>(v.face_count))
                ? 0
                : 1;
      }
    }
    stats_.refine_seconds += seconds_since(t0);
    slot.views.clear();
  }

  EglOptions options_;
  egl::Context context_;
  const Mesh& mesh_;
  const TriangleGrid& grid_;
  EglStats stats_;

  GLuint mesh_program_ = 0, point_program_ = 0, vertex_buffer_ = 0, point_vao_ = 0, point_fbo_ = 0;
  GLint loc_mesh_view_index_ = -1, loc_point_tolerance_ = -1;
  GrowingBuffer samples_;
  std::array<Slot, 2> slots_;
  std::vector<float> sample_data_;
  double tolerance_mm_ = 0;
  std::atomic<Index>* next_gun_ = nullptr;
  bool exhausted_ = false;
  static constexpr int kDepthCells = 32;  // image cells per side for drop_hidden_faces
  struct EyeSample {
    double tx, ty, z;  // tangents across the axis, depth along it (mm)
  };
  std::vector<EyeSample> eye_;  // this view's candidates
  std::array<float, kDepthCells * kDepthCells> deepest_;
};

/// The backend: the mesh and its triangle grid, shared read-only by one renderer (GL context)
/// per thread of a test() call.
class EglBackend final : public OcclusionBackend {
 public:
  EglBackend(const Mesh& mesh, const EglOptions& o) : options_(o), mesh_(mesh), grid_(mesh_, o.cull_cell_mm) {
    const int n = o.threads > 0 ? o.threads : std::max(1, omp_get_max_threads());
    renderers_.reserve(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) renderers_.push_back(std::make_unique<Renderer>(mesh_, grid_, o));
  }

  std::string name() const override { return "egl"; }
  std::string description() const override {
    std::ostringstream s;
    s << renderers_.front()->context().description() << "; " << renderers_.size() << " context"
      << (renderers_.size() == 1 ? "" : "s") << ", " << options_.tile_px << " px views, " << options_.atlas_px
      << " px atlas";
    return s.str();
  }
  EglStats last_stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
  }

  void test(const Points& g, const Points& axes, const Points& sp, const PairSet& cand, double tol,
            std::vector<std::uint8_t>& visible) override {
    std::lock_guard lock(mutex_);  // one call at a time: each renderer's GL state is its own
    const auto t0 = Clock::now();
    visible.assign(cand.samples.size(), 0);
    std::atomic<Index> next_gun{0};
    const size_t n = std::min<size_t>(renderers_.size(), static_cast<size_t>(std::max<Index>(1, cand.num_guns() / 64)));
    std::vector<std::exception_ptr> errors(n);
    auto work = [&](size_t k) {
      try {
        renderers_[k]->run(g, axes, sp, cand, tol, visible, next_gun);
      } catch (...) {
        errors[k] = std::current_exception();
        next_gun = cand.num_guns();  // the others stop at their next batch
      }
    };
    std::vector<std::thread> threads;
    for (size_t k = 1; k < n; ++k) threads.emplace_back(work, k);
    work(0);
    for (auto& t : threads) t.join();
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
    stats_ = {};
    for (size_t k = 0; k < n; ++k) {
      const EglStats& s = renderers_[k]->stats();
      stats_.views += s.views;
      stats_.batches += s.batches;
      stats_.triangles_drawn += s.triangles_drawn;
      stats_.pairs_rendered += s.pairs_rendered;
      stats_.pairs_refined += s.pairs_refined;
      stats_.pairs_outside_view += s.pairs_outside_view;
      stats_.cull_seconds += s.cull_seconds;
      stats_.submit_seconds += s.submit_seconds;
      stats_.wait_seconds += s.wait_seconds;
      stats_.refine_seconds += s.refine_seconds;
    }
    stats_.contexts = static_cast<int>(n);
    stats_.seconds = seconds_since(t0);
  }

 private:
  EglOptions options_;
  Mesh mesh_;
  TriangleGrid grid_;
  std::vector<std::unique_ptr<Renderer>> renderers_;
  mutable std::mutex mutex_;
  EglStats stats_;
};

}  // namespace

std::unique_ptr<OcclusionBackend> make_egl_backend(const Mesh& occluders, const EglOptions& options) {
  std::string error;
  if (!options.validate(&error)) throw usage_error("EGL options: " + error);
  return std::make_unique<EglBackend>(occluders, options);
}

bool egl_display_available(std::string* why, const EglOptions& options) {
  try {
    egl::DisplayRef display(options);
    return true;
  } catch (const Error& e) {
    if (why) *why = e.what();
    return false;
  }
}

std::string egl_renderer_description(const EglOptions& options) {
  std::string error;
  if (!options.validate(&error)) throw usage_error("EGL options: " + error);
  return egl::Context(options).description();
}

EglStats egl_last_stats(const OcclusionBackend& backend) {
  if (const auto* egl = dynamic_cast<const EglBackend*>(&backend)) return egl->last_stats();
  return {};
}

}  // namespace sprayplan
