// One batch = one depth-only framebuffer of (atlas/tile)² tiles, one view per tile:
//   1. CPU: per gun, a square view just wide and deep enough for its candidates, and the
//      triangles that can hide one of them, from the triangle grid.
//   2. GL: the culled triangles' depth into the gun's tile (reversed-Z float depth, so the near
//      plane can sit at a micrometre, with a slope-scaled offset), then all the batch's
//      candidates as points in one draw, each comparing its depth with the 2 × 2 pixel centres
//      around its exact position and storing a verdict in its pair's slot of a shader-storage
//      buffer: visible (all four in front), occluded (none) or ambiguous (an occluder's edge
//      crosses the square).
//   3. One fence and one read-back of the batch's flags; ambiguous pairs are decided exactly on
//      the CPU against the view's culled triangles. Two sets of buffers alternate, so the CPU
//      prepares batch k + 1 while batch k rasterises.
#include "egl_renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "egl_shaders.h"
#include "gl_helpers.h"
#include "sprayplan/error.h"
#include "sprayplan/stopwatch.h"

namespace sprayplan::egl {

namespace {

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

}  // namespace

class Renderer::Impl {
 public:
  Impl(const Mesh& mesh, const TriangleGrid& grid, const EglOptions& o)
      : options_(o), context_(o), mesh_(mesh), grid_(grid) {
    egl::Context::Current current(context_);
    try {
      create_gl_objects();
    } catch (...) {
      destroy_gl_objects();
      throw;
    }
  }

  ~Impl() {
    try {
      egl::Context::Current current(context_);
      destroy_gl_objects();
    } catch (...) {
      // The context goes anyway (eglDestroyContext in ~Context frees its objects with it).
    }
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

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

Renderer::Renderer(const Mesh& mesh, const TriangleGrid& grid, const EglOptions& options)
    : impl_(std::make_unique<Impl>(mesh, grid, options)) {}
Renderer::~Renderer() = default;
const Context& Renderer::context() const { return impl_->context(); }
const EglStats& Renderer::stats() const { return impl_->stats(); }
void Renderer::run(const Points& gun_positions, const Points& gun_axes, const Points& sample_positions,
                   const PairSet& candidates, double hit_tolerance_mm, std::vector<std::uint8_t>& visible,
                   std::atomic<Index>& next_gun) {
  impl_->run(gun_positions, gun_axes, sample_positions, candidates, hit_tolerance_mm, visible, next_gun);
}

}  // namespace sprayplan::egl
