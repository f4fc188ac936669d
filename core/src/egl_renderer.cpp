// The paper's item buffer (§4.2), batched. One batch = one framebuffer of (atlas/tile)² tiles,
// one gun's view per tile:
//   1. CPU: per gun, a square view just wide and deep enough for its candidates, and the
//      triangles that can hide one of them, from the triangle grid.
//   2. GL: the culled triangles' face ids into the gun's tile, the depth buffer keeping the
//      nearest (reversed-Z float depth, so the near plane can sit at a micrometre; no bias);
//      then one compute dispatch that reads, for every candidate of the batch, the owners of the
//      2 × 2 pixel centres around it.
//   3. One fence and one read-back of those owners; the CPU judges each pair from them
//      (decide() below), exactly against the owner faces, and sends what they cannot settle to
//      the exact segment test against the view's triangles. Two sets of buffers alternate, so
//      that on a GPU the CPU prepares batch k + 1 while batch k rasterises (llvmpipe does most
//      of a batch's work within the submitting calls: the wait for its fence is near zero).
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
#include "sprayplan/segment_triangle.h"
#include "sprayplan/stopwatch.h"

namespace sprayplan::egl {

namespace {

struct View {
  Index gun_index;
  GpuView gpu;
  // The camera in double precision, to turn a pixel centre back into a ray: a pixel at tangents
  // (tx, ty) sees along a + tx·u + ty·w from the gun; the tile spans cx ± half, cy ± half.
  Eigen::Vector3d gun, a, u, w;
  double cx, cy, half;
  std::int64_t face_first, face_count;  // in Slot::faces (and ×3 in Slot::index_data)
  std::int64_t thin_first, thin_count;  // in Slot::thin
  std::int64_t thin_cells;              // in Slot::thin_begin: kThinCells² + 1 offsets into Slot::thin_items
  std::int64_t pair_first, pair_count;
};

/// A triangle that may cover a sample's position in the image without covering any of the
/// pixel centres around it, with its bounding box in window coordinates.
struct ThinFace {
  Index face;
  float x0, y0, x1, y1;
};

/// One in-flight batch: its own framebuffer and buffers, so the next one can be built meanwhile.
struct Slot {
  GLuint fbo = 0, items = 0, depth = 0, mesh_vao = 0;  // items: an R32UI texture; depth: a renderbuffer
  GrowingBuffer indices, pairs, owners, views_buffer;
  GLsync fence = nullptr;
  std::vector<View> views;
  std::vector<Index> faces;                          // each view's culled faces
  std::vector<ThinFace> thin;                        // ... those of them thinner than kThinPx in the view's image
  std::vector<std::int32_t> thin_begin, thin_items;  // ... binned by image cell, CSR
  std::vector<std::uint32_t> index_data;
  std::vector<std::uint32_t> pair_sample;  // per rendered pair of the batch: its sample
  std::vector<std::int64_t> pair_global;   // ... its index in the caller's candidates
  std::vector<std::uint32_t> pair_data;    // (sample, view) per pair, for the GPU
  std::vector<GpuView> gpu_views;
  std::vector<std::uint32_t> owner_data;  // kOwnerWords per pair, from the GPU
};

// Per pair from the gather pass: four owners (face id + 1, 0 for none), corner q at pixel
// (x + (q & 1), y + (q >> 1)), then x | y << 16, or kOutside.
constexpr int kOwnerWords = 5;
constexpr std::uint32_t kOutside = 0xFFFFFFFFu;

}  // namespace

class Renderer::Impl {
 public:
  Impl(const Mesh& mesh, const TriangleGrid& grid, const EglOptions& o)
      : options_(o), context_(o), mesh_(mesh), grid_(grid), drawn_(static_cast<size_t>(mesh.num_faces()), 0) {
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

  void run(const Points& g, const Points& axes, const Points& sp, const std::vector<Index>& own_face,
           const PairSet& cand, double tol, std::vector<std::uint8_t>& visible, std::atomic<Index>& next_gun) {
    const auto t0 = Clock::now();
    stats_ = {};
    egl::Context::Current current(context_);
    upload_samples(sp);
    own_face_ = &own_face;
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
      if (in_flight) collect(*in_flight, sp, tol, visible);
      in_flight = slot.views.empty() ? nullptr : &slot;
      if (exhausted_) break;
      active ^= 1;
    }
    if (in_flight) collect(*in_flight, sp, tol, visible);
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
    item_program_ = link(header, {kViewBlock, kItemVertex}, {kItemFragment}, "item buffer");
    gather_program_ = link_compute(header, {kViewBlock, kGather}, "owner gathering");
    loc_gather_pair_count_ = glGetUniformLocation(gather_program_, "pair_count");
    loc_item_view_index_ = glGetUniformLocation(item_program_, "view_index");
    GLint max_size = 0;
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
    if (max_size < options_.atlas_px)
      throw environment_error("EGL visibility: atlas_px " + std::to_string(options_.atlas_px) +
                              " exceeds the renderer's maximum texture size " + std::to_string(max_size));

    // The mesh's vertices, then one more copy of each face's first corner carrying the face's
    // id: a face is drawn as (corner 1, corner 2, its copy), so that its last vertex — the
    // provoking one, whose flat attribute the whole face takes — is its own, while its other two
    // corners are shared and llvmpipe's vertex cache reuses them (three vertices of its own per
    // face cost a third more vertex work). Float positions, relative to nothing in particular:
    // parts are below a few metres, where float keeps about 1e-4 mm, and only the owners come
    // from them — every decision is taken in double.
    struct Vertex {
      float x, y, z;
      std::uint32_t face;
    };
    const size_t nv = static_cast<size_t>(mesh_.num_vertices());
    std::vector<Vertex> v(nv + static_cast<size_t>(mesh_.num_faces()));
    auto vertex = [](const Eigen::Vector3d& p, std::uint32_t face) {
      return Vertex{static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), face};
    };
    for (Index i = 0; i < mesh_.num_vertices(); ++i) v[i] = vertex(mesh_.vertices.row(i).transpose(), 0);
    for (Index f = 0; f < mesh_.num_faces(); ++f) v[nv + f] = vertex(mesh_.corner(f, 0), static_cast<std::uint32_t>(f));
    glGenBuffers(1, &vertex_buffer_);
    glBindBuffer(GL_ARRAY_BUFFER, vertex_buffer_);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(std::max<size_t>(16, v.size() * sizeof(Vertex))),
                 v.empty() ? nullptr : v.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &samples_.id);
    for (Slot& s : slots_) {
      glGenVertexArrays(1, &s.mesh_vao);
      glBindVertexArray(s.mesh_vao);
      glBindBuffer(GL_ARRAY_BUFFER, vertex_buffer_);
      glEnableVertexAttribArray(0);
      glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), nullptr);
      glEnableVertexAttribArray(1);
      glVertexAttribIPointer(
          1, 1, GL_UNSIGNED_INT, sizeof(Vertex),
          reinterpret_cast<const void*>(offsetof(Vertex, face)));  // NOLINT(performance-no-int-to-ptr)
      glGenBuffers(1, &s.indices.id);
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, s.indices.id);  // recorded in the VAO
      glBindVertexArray(0);
      glGenBuffers(1, &s.pairs.id);
      glGenBuffers(1, &s.owners.id);
      glGenBuffers(1, &s.views_buffer.id);
      glGenTextures(1, &s.items);
      glBindTexture(GL_TEXTURE_2D, s.items);
      glTexStorage2D(GL_TEXTURE_2D, 1, GL_R32UI, options_.atlas_px, options_.atlas_px);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glGenRenderbuffers(1, &s.depth);
      glBindRenderbuffer(GL_RENDERBUFFER, s.depth);
      glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, options_.atlas_px, options_.atlas_px);
      glGenFramebuffers(1, &s.fbo);
      glBindFramebuffer(GL_FRAMEBUFFER, s.fbo);
      glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, s.items, 0);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, s.depth);
      glDrawBuffer(GL_COLOR_ATTACHMENT0);
      glReadBuffer(GL_NONE);
      if (const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER); status != GL_FRAMEBUFFER_COMPLETE)
        throw environment_error("EGL visibility: item-buffer framebuffer incomplete (status " + std::to_string(status) +
                                ")");
    }
    glBindTexture(GL_TEXTURE_2D, 0);
    glBindRenderbuffer(GL_RENDERBUFFER, 0);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    // Reversed Z into [0, 1] with a float depth buffer: relative depth precision is then about
    // 1e-7 at every distance, so the near plane can sit at a micrometre (a gun that has just
    // crossed a wall must see that wall).
    glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_GREATER);
    // Back faces of open sheets hide what lies behind them; those of closed solids are culled
    // on the CPU already (drop_hidden_faces), before they cost any vertex work.
    glDisable(GL_CULL_FACE);
    glDisable(GL_MULTISAMPLE);
    glDisable(GL_DITHER);
    glProvokingVertex(GL_LAST_VERTEX_CONVENTION);  // the default, which the vertex layout relies on
    check_gl("while creating the renderer");
  }

  void destroy_gl_objects() {
    for (Slot& s : slots_) {
      if (s.fence) glDeleteSync(s.fence);
      s.fence = nullptr;
      glDeleteFramebuffers(1, &s.fbo);
      glDeleteTextures(1, &s.items);
      glDeleteRenderbuffers(1, &s.depth);
      glDeleteVertexArrays(1, &s.mesh_vao);
      glDeleteBuffers(1, &s.indices.id);
      glDeleteBuffers(1, &s.pairs.id);
      glDeleteBuffers(1, &s.owners.id);
      glDeleteBuffers(1, &s.views_buffer.id);
      s = Slot{};
    }
    glDeleteBuffers(1, &samples_.id);
    glDeleteBuffers(1, &vertex_buffer_);
    glDeleteProgram(item_program_);
    glDeleteProgram(gather_program_);
    vertex_buffer_ = item_program_ = gather_program_ = 0;
    samples_ = {};
  }

  void upload_samples(const Points& sp) {
    sample_data_.resize(static_cast<size_t>(sp.rows()) * 4);
    for (Index i = 0; i < sp.rows(); ++i) {
      for (int c = 0; c < 3; ++c) sample_data_[4 * static_cast<size_t>(i) + c] = static_cast<float>(sp(i, c));
      sample_data_[4 * static_cast<size_t>(i) + 3] = 1;
    }
    samples_.upload(GL_SHADER_STORAGE_BUFFER, sample_data_.data(),
                    std::max<size_t>(16, sample_data_.size() * sizeof(float)));
  }

  /// Fills `slot` with the next guns' views until the atlas is full or the guns run out; pairs
  /// a view cannot hold are decided here on the CPU.
  void prepare(Slot& slot, const Points& g, const Points& axes, const Points& sp, const PairSet& cand, double tol,
               std::vector<std::uint8_t>& visible) {
    slot.views.clear();
    slot.faces.clear();
    slot.thin.clear();
    slot.thin_begin.clear();
    slot.thin_items.clear();
    slot.index_data.clear();
    slot.pair_sample.clear();
    slot.pair_global.clear();
    const int tiles = options_.atlas_px / options_.tile_px;
    const double tile = options_.tile_px;
    // A view's half-width covers its widest candidate plus two pixels on either side, so that
    // the 2 × 2 pixel centres around every sample stay inside its own tile.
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
      view.gun = gun;
      view.a = a;
      view.u = u;
      view.w = w;
      view.cx = cx;
      view.cy = cy;
      view.half = half;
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
      view.thin_first = static_cast<std::int64_t>(slot.thin.size());
      drop_hidden_faces(view, slot);
      view.face_count = static_cast<std::int64_t>(slot.faces.size()) - view.face_first;
      view.thin_count = static_cast<std::int64_t>(slot.thin.size()) - view.thin_first;
      bin_thin_faces(view, slot);
      stats_.thin_faces += view.thin_count;
      view.pair_first = first;
      view.pair_count = count;
      slot.views.push_back(view);
      stats_.triangles_drawn += view.face_count;
      stats_.pairs_rendered += count;
    }
    slot.index_data.resize(3 * slot.faces.size());
    for (size_t k = 0; k < slot.faces.size(); ++k) {
      const Index f = slot.faces[k];
      slot.index_data[3 * k] = static_cast<std::uint32_t>(grid_.corner(f, 1));
      slot.index_data[3 * k + 1] = static_cast<std::uint32_t>(grid_.corner(f, 2));
      slot.index_data[3 * k + 2] =
          static_cast<std::uint32_t>(mesh_.num_vertices() + f);  // provoking: see create_gl_objects
    }
  }

  /// Appends face f (one that may_be_thin) to slot.thin if it is a sliver in the view's image
  /// that can stand alone:
  /// thinner than kThinPx, with an edge on the outline of what is drawn (a boundary edge, an
  /// edge to a face turned the other way, or to a face not drawn in this view), or reaching near
  /// the gun. The item buffer samples each pixel at its centre, so such a sliver — a rib's end
  /// face seen from afar, a sheet seen edge-on — can cover a sample's position and none of the
  /// four centres around it; decide() tests those faces exactly instead. A face at least a pixel
  /// wide that covers the position covers a centre too (a strip that misses all four corners of
  /// a unit square is narrower than 1), but near a sharp vertex; and a thin face inside a
  /// surface hands the centres to its neighbours, which lie in front of the sample just as it
  /// does.
  void note_if_thin(const View& v, Index f, Slot& slot) const {
    const double px_per_tan = options_.tile_px / (2 * v.half);
    if (grid_.centre(f).dot(v.a) - v.gun.dot(v.a) - grid_.radius(f) > 4 * options_.near_mm) {
      const bool front = grid_.normal(f).dot(v.gun - mesh_.corner(f, 0)) > 0;
      bool outline = false;
      for (int k = 0; k < 3 && !outline; ++k) {
        const Index g = grid_.neighbour(f, k);
        outline = g < 0 || drawn_[g] != view_serial_ || (grid_.normal(g).dot(v.gun - mesh_.corner(g, 0)) > 0) != front;
      }
      if (!outline) return;
    }
    std::array<Eigen::Vector2d, 3> p;
    bool near = false;
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d r = mesh_.corner(f, c) - v.gun;
      const double z = r.dot(v.a);
      near |= !(z > 4 * options_.near_mm);
      p[c] = {v.gpu.tile[0] + (r.dot(v.u) / z - v.cx + v.half) * px_per_tan,
              v.gpu.tile[1] + (r.dot(v.w) / z - v.cy + v.half) * px_per_tan};
    }
    const double area2 = std::abs((p[1] - p[0]).x() * (p[2] - p[0]).y() - (p[1] - p[0]).y() * (p[2] - p[0]).x());
    const double longest = std::max({(p[1] - p[0]).norm(), (p[2] - p[1]).norm(), (p[0] - p[2]).norm()});
    if (!near && area2 >= kThinPx * longest) return;  // its smallest altitude is area2 / longest
    Eigen::AlignedBox2d box;
    for (const auto& q : p) box.extend(q);
    if (near) box = Eigen::AlignedBox2d(Eigen::Vector2d::Constant(-1e30), Eigen::Vector2d::Constant(1e30));
    slot.thin.push_back({f, static_cast<float>(box.min().x()), static_cast<float>(box.min().y()),
                         static_cast<float>(box.max().x()), static_cast<float>(box.max().y())});
  }

  /// False when face f (rc = its ball's centre − the gun, zc = rc·a, rad its radius) is surely
  /// at least 1.25·kThinPx wide in the view's image. Most faces are, which this bound shows
  /// without projecting them: seen along rc, a face's smallest altitude h shrinks to no less
  /// than h·|n·rc|/|rc| (its area shrinks by that factor, its longest edge does not grow), and
  /// perspective at depth z divides by z (the farthest depth of its ball, with a quarter to
  /// spare for its spread).
  bool may_be_thin(const View& v, Index f, const Eigen::Vector3d& rc, double zc, double rad) const {
    if (!(zc - rad > 4 * options_.near_mm)) return true;
    const double h = grid_.min_altitude(f) * grid_.unit_normal(f).dot(rc) * options_.tile_px / (2 * v.half),
                 far = zc + rad;
    return h * h < (1.25 * kThinPx) * (1.25 * kThinPx) * rc.squaredNorm() * far * far;
  }

  /// The view's slivers by image cell, each in every cell its box grown by a pixel touches, so
  /// that the one cell holding a square's middle lists every sliver whose box meets the square.
  void bin_thin_faces(View& v, Slot& slot) const {
    constexpr int n = kThinCells;
    const double cell_px = double(options_.tile_px) / n;
    v.thin_cells = static_cast<std::int64_t>(slot.thin_begin.size());
    auto range = [&](const ThinFace& t, int axis, int& c0, int& c1) {
      const double lo = (axis ? t.y0 : t.x0) - 1 - v.gpu.tile[axis], hi = (axis ? t.y1 : t.x1) + 1 - v.gpu.tile[axis];
      c0 = static_cast<int>(std::clamp(std::floor(lo / cell_px), 0.0, n - 1.0));
      c1 = static_cast<int>(std::clamp(std::floor(hi / cell_px), 0.0, n - 1.0));
    };
    std::array<std::int32_t, n * n + 1> count{};
    for (std::int64_t k = v.thin_first; k < v.thin_first + v.thin_count; ++k) {
      int x0, x1, y0, y1;
      range(slot.thin[k], 0, x0, x1);
      range(slot.thin[k], 1, y0, y1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) ++count[y * n + x + 1];
    }
    const std::int32_t base = static_cast<std::int32_t>(slot.thin_items.size());
    for (int c = 0; c < n * n; ++c) count[c + 1] += count[c];
    for (int c = 0; c <= n * n; ++c) slot.thin_begin.push_back(base + count[c]);
    slot.thin_items.resize(static_cast<size_t>(base) + static_cast<size_t>(count[n * n]));
    for (std::int64_t k = v.thin_first; k < v.thin_first + v.thin_count; ++k) {
      int x0, x1, y0, y1;
      range(slot.thin[k], 0, x0, x1);
      range(slot.thin[k], 1, y0, y1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) slot.thin_items[base + count[y * n + x]++] = static_cast<std::int32_t>(k);
    }
  }

  /// The cell (of kRefineCells² over the view) that holds the projection of point p, which lies
  /// in the view; or the extra cell kRefineCells² for points at or behind the gun's plane.
  int image_cell(const View& v, const Eigen::Vector3d& p) const {
    const Eigen::Vector3d r = p - v.gun;
    const double z = r.dot(v.a);
    if (!(z > 0)) return kRefineCells * kRefineCells;
    const double to_cell = kRefineCells / (2 * v.half);
    const int x =
        std::clamp(static_cast<int>(std::floor((r.dot(v.u) / z - v.cx + v.half) * to_cell)), 0, kRefineCells - 1);
    const int y =
        std::clamp(static_cast<int>(std::floor((r.dot(v.w) / z - v.cy + v.half) * to_cell)), 0, kRefineCells - 1);
    return y * kRefineCells + x;
  }

  /// Bins the view's faces by the image cells their balls' projections can touch (a ball that
  /// reaches behind the gun's plane, into every cell), for the exact tests of a view with many
  /// pairs to refine: they then try the few faces around each sample, not all the view's.
  void bin_view_faces(const View& v, const Slot& slot) {
    constexpr int n = kRefineCells;
    const double to_cell = n / (2 * v.half);
    auto range = [&](Index f, int& x0, int& x1, int& y0, int& y1) {
      const Eigen::Vector3d r = grid_.centre(f) - v.gun;
      const double rad = grid_.radius(f), z = r.dot(v.a);
      if (!(z - rad > 0)) return x0 = y0 = 0, x1 = y1 = n - 1, void();
      // The ball lies in the box x ± rad, z ± rad, whose tangents are extreme at its corners.
      const double x = r.dot(v.u), y = r.dot(v.w), i0 = 1 / (z - rad), i1 = 1 / (z + rad);
      auto cell = [&](double t, double c) {
        return std::clamp(static_cast<int>(std::floor((t - c + v.half) * to_cell)), 0, n - 1);
      };
      x0 = cell(std::min((x - rad) * i0, (x - rad) * i1), v.cx),
      x1 = cell(std::max((x + rad) * i0, (x + rad) * i1), v.cx);
      y0 = cell(std::min((y - rad) * i0, (y - rad) * i1), v.cy),
      y1 = cell(std::max((y + rad) * i0, (y + rad) * i1), v.cy);
    };
    // Cell n·n (points behind the gun's plane) gets every face.
    view_bins_.assign(n * n + 2, 0);
    for (std::int64_t k = v.face_first; k < v.face_first + v.face_count; ++k) {
      int x0, x1, y0, y1;
      range(slot.faces[k], x0, x1, y0, y1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) ++view_bins_[y * n + x + 1];
      ++view_bins_[n * n + 1];
    }
    for (int c = 0; c < n * n + 1; ++c) view_bins_[c + 1] += view_bins_[c];
    view_faces_.resize(static_cast<size_t>(view_bins_[n * n + 1]));
    std::vector<std::int32_t>& fill = view_fill_;
    fill.assign(view_bins_.begin(), view_bins_.end() - 1);
    for (std::int64_t k = v.face_first; k < v.face_first + v.face_count; ++k) {
      const Index f = slot.faces[k];
      int x0, x1, y0, y1;
      range(f, x0, x1, y0, y1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) view_faces_[fill[y * n + x]++] = f;
      view_faces_[fill[n * n]++] = f;
    }
  }

  /// Removes from faces[first..] the faces that lie behind every candidate near them in the
  /// image: they can hide nothing. The image is split into kDepthCells² cells holding the
  /// deepest candidate of the cell and its eight neighbours (a sample's owners are read a
  /// pixel around it); a face goes when the near side of its bounding ball is deeper than every
  /// cell its projection may touch. Views that reach candidates far away (across a channel,
  /// or past a part's edge down to a flange) lose most of their triangles this way: only the
  /// cells around those candidates go deep. (Testing also which side of each face's plane the
  /// candidates lie on removed only 5 % more faces on the B-pillar at twice the cost: most of
  /// what stays really is in front of occluded candidates.) Back faces of closed solids go
  /// too (TriangleGrid::faces_away_within_solid says why they can hide nothing). The faces kept
  /// that are slivers in this view go to slot.thin as well (note_if_thin).
  void drop_hidden_faces(const View& view, Slot& slot) {
    const Eigen::Vector3d &gun = view.gun, &a = view.a, &u = view.u, &w = view.w;
    const double cx = view.cx, cy = view.cy, half = view.half;
    std::vector<Index>& faces = slot.faces;
    const size_t first = static_cast<size_t>(view.face_first);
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
      if (grid_.faces_away_within_solid(f, gun)) continue;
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
      if (!needed) continue;
      faces[keep++] = f;
      drawn_[f] = view_serial_;
      if (may_be_thin(view, f, v, z, r)) suspects_.push_back(f);
    }
    faces.resize(keep);
    // Only now is it known which faces this view draws (note_if_thin asks of the neighbours).
    for (Index f : suspects_) note_if_thin(view, f, slot);
    suspects_.clear();
    ++view_serial_;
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
    slot.indices.upload(GL_ELEMENT_ARRAY_BUFFER, slot.index_data.data(),
                        slot.index_data.size() * sizeof(std::uint32_t));
    slot.views_buffer.upload(GL_SHADER_STORAGE_BUFFER, slot.gpu_views.data(), slot.gpu_views.size() * sizeof(GpuView));
    slot.pairs.upload(GL_SHADER_STORAGE_BUFFER, slot.pair_data.data(), slot.pair_data.size() * sizeof(std::uint32_t));
    slot.owners.reserve(GL_SHADER_STORAGE_BUFFER, pairs * kOwnerWords * sizeof(std::uint32_t));
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, samples_.id);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, slot.pairs.id);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, slot.owners.id);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, slot.views_buffer.id);

    // One clear for the whole atlas (a clear per view would be a scissored quad each).
    glBindFramebuffer(GL_FRAMEBUFFER, slot.fbo);
    glViewport(0, 0, options_.atlas_px, options_.atlas_px);
    glDepthMask(GL_TRUE);
    const GLuint no_face[4] = {0, 0, 0, 0};
    const GLfloat farthest = 0;
    glClearBufferuiv(GL_COLOR, 0, no_face);
    glClearBufferfv(GL_DEPTH, 0, &farthest);

    // Pass 1: every view's triangles into its tile, each writing its face id.
    glUseProgram(item_program_);
    for (size_t k = 0; k < slot.views.size(); ++k) {
      const View& v = slot.views[k];
      if (v.face_count == 0) continue;
      glViewport(v.gpu.tile[0], v.gpu.tile[1], options_.tile_px, options_.tile_px);
      glUniform1i(loc_item_view_index_, static_cast<GLint>(k));
      glDrawElements(
          GL_TRIANGLES, static_cast<GLsizei>(3 * v.face_count), GL_UNSIGNED_INT,
          // NOLINTNEXTLINE(performance-no-int-to-ptr): GL takes a buffer offset as a pointer
          reinterpret_cast<const void*>(static_cast<std::uintptr_t>(3 * v.face_first * sizeof(std::uint32_t))));
    }

    glBindVertexArray(0);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);

    // Pass 2: the owners around every candidate of the batch.
    glUseProgram(gather_program_);
    glUniform1ui(loc_gather_pair_count_, static_cast<GLuint>(pairs));
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, slot.items);
    glDispatchCompute(static_cast<GLuint>((pairs + 63) / 64), 1, 1);
    glBindTexture(GL_TEXTURE_2D, 0);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    slot.fence = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
    glFlush();  // start rasterising now; the CPU builds the next batch meanwhile
    stats_.submit_seconds += seconds_since(t0);
  }

  void collect(Slot& slot, const Points& sp, double tol, std::vector<std::uint8_t>& visible) {
    auto t0 = Clock::now();
    if (slot.fence) {
      while (glClientWaitSync(slot.fence, GL_SYNC_FLUSH_COMMANDS_BIT, 1'000'000'000) == GL_TIMEOUT_EXPIRED) {
      }
      glDeleteSync(slot.fence);
      slot.fence = nullptr;
    }
    const size_t pairs = slot.pair_sample.size();
    slot.owner_data.resize(pairs * kOwnerWords);
    glBindBuffer(GL_SHADER_STORAGE_BUFFER, slot.owners.id);
    if (pairs)
      glGetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0,
                         static_cast<GLsizeiptr>(pairs * kOwnerWords * sizeof(std::uint32_t)), slot.owner_data.data());
    stats_.wait_seconds += seconds_since(t0);
    t0 = Clock::now();
    double refine = 0;
    for (const View& v : slot.views) {
      unsure_.clear();
      for (std::int64_t k = v.pair_first; k < v.pair_first + v.pair_count; ++k) {
        const Index i = static_cast<Index>(slot.pair_sample[k]);
        const Verdict verdict = decide(v, slot, sp.row(i).transpose(), (*own_face_)[i],
                                       &slot.owner_data[kOwnerWords * static_cast<size_t>(k)], tol);
        if (verdict == Verdict::kUnsure)
          unsure_.push_back(k);
        else
          visible[slot.pair_global[k]] = verdict == Verdict::kVisible ? 1 : 0;
      }
      if (unsure_.empty()) continue;
      // An occluder's edge or a foreign surface within reach of the sample: decide exactly.
      const auto tr = Clock::now();
      stats_.pairs_refined += static_cast<std::int64_t>(unsure_.size());
      const Index* faces = slot.faces.data() + v.face_first;
      const bool binned = unsure_.size() >= kBinFrom;
      if (binned) bin_view_faces(v, slot);
      for (std::int64_t k : unsure_) {
        const Eigen::Vector3d s = sp.row(slot.pair_sample[k]).transpose();
        bool occluded;
        if (binned) {
          // Only the faces whose image can hold the sample's: a face that the segment crosses
          // covers the sample's projection, so its ball's does.
          const std::int32_t* cell = &view_bins_[static_cast<size_t>(image_cell(v, s))];
          occluded =
              grid_.occluded(v.gun, s, tol, view_faces_.data() + cell[0], static_cast<size_t>(cell[1] - cell[0]));
        } else {
          occluded = grid_.occluded(v.gun, s, tol, faces, static_cast<size_t>(v.face_count));
        }
        visible[slot.pair_global[k]] = occluded ? 0 : 1;
      }
      refine += seconds_since(tr);
    }
    stats_.refine_seconds += refine;
    stats_.decide_seconds += seconds_since(t0) - refine;
    slot.views.clear();
  }

  enum class Verdict { kVisible, kOccluded, kUnsure };

  /// One pair from the owners of the four pixel centres around its sample s (own: s's own
  /// face, -1 if none). All in double precision:
  /// - an owner that the segment from the gun to s crosses (SPEC §2, exactly) proves occlusion;
  /// - a corner is clear when nothing owns it, when its owner is s's own face, or when its owner
  ///   lies there on or beyond the plane of s's own face (s's own surface continuing, across
  ///   whatever edges and components: it is recognised by where it lies, not by how deep it
  ///   looks, so no bias is needed however steeply it is seen — and a wall that rises in front
  ///   of that plane is not mistaken for it), or deeper than s;
  /// - four clear corners mean visible: whatever hid s would show at a corner (an occluder's
  ///   edge between s and a corner separates the corners), unless it is smaller than a pixel;
  /// - anything else is left to the exact test: an occluder's silhouette within a pixel, a
  ///   foreign surface meeting s's own (a rib's foot), a vertex of an occluder inside the square.
  Verdict decide(const View& v, const Slot& slot, const Eigen::Vector3d& s, Index own, const std::uint32_t* owner,
                 double tol) const {
    if (owner[4] == kOutside) return Verdict::kUnsure;
    const Eigen::Vector3d to_s = s - v.gun;
    // The segment's length and direction only when an owner or a sliver needs them: most
    // visible pairs see their own face at all four centres and no sliver near.
    double len = -1;
    Eigen::Vector3d dir = Eigen::Vector3d::Zero();
    auto crosses = [&](Index f) {
      if (len < 0) len = to_s.norm(), dir = to_s / len;
      return ray_triangle_distance(v.gun, dir, mesh_.corner(f, 0), mesh_.corner(f, 1), mesh_.corner(f, 2)) < len - tol;
    };
    const double depth = to_s.dot(v.a), margin = tol + 1e-6 * depth;
    // s's own plane: the segment runs on the gun's side of it, whichever side that is.
    const Eigen::Vector3d own_n = own >= 0 ? grid_.normal(own) : Eigen::Vector3d::Zero();
    const double own_offset = own_n.dot(to_s);
    const int px = static_cast<int>(owner[4] & 0xFFFFu), py = static_cast<int>(owner[4] >> 16);
    bool clear = true;
    std::array<Index, 4> tested{};
    int n_tested = 0;
    for (int q = 0; q < 4; ++q) {
      if (owner[q] == 0) continue;
      const Index f = static_cast<Index>(owner[q] - 1);
      if (f == own) continue;  // a plane meets the segment once: at s
      const Eigen::Vector3d v0 = mesh_.corner(f, 0);
      if (std::find(tested.begin(), tested.begin() + n_tested, f) == tested.begin() + n_tested) {
        if (crosses(f)) return Verdict::kOccluded;
        tested[n_tested++] = f;
      }
      // A face of s's small neighbourhood (sharing a vertex with its own face) that bends away
      // from its plane by less than 30° is s's own surface too, wherever it lies: on a
      // concave surface it rises in front of that plane by its sagitta, which a grazing view
      // makes wider than any margin. (A wall standing at the face's edge is no such case.)
      if (!clear ||
          (own >= 0 && grid_.unit_normal(own).dot(grid_.unit_normal(f)) >= kCosBend && grid_.share_vertex(own, f)))
        continue;
      // The owner's depth along this corner's ray is its plane's there, since it covers the corner.
      const double tx = v.cx + v.half * (2 * (px + (q & 1) + 0.5 - v.gpu.tile[0]) / options_.tile_px - 1);
      const double ty = v.cy + v.half * (2 * (py + (q >> 1) + 0.5 - v.gpu.tile[1]) / options_.tile_px - 1);
      const Eigen::Vector3d ray = v.a + tx * v.u + ty * v.w;  // unit depth along the axis
      const Eigen::Vector3d& n = grid_.normal(f);
      const double along = n.dot(ray);
      if (along == 0) {
        clear = false;
        continue;
      }
      const double z = n.dot(v0 - v.gun) / along;
      if (z > depth + margin) continue;
      if (const double own_along = own_n.dot(ray); own_along != 0) {
        // Where the corner's ray meets s's plane, if ahead of the gun.
        const double own_z = own_offset / own_along;
        if (own_z > 0 && z >= own_z - margin) continue;
      }
      clear = false;
    }
    if (!clear) return Verdict::kUnsure;
    // The slivers whose box reaches the square of the four centres (window x in [px + 0.5,
    // px + 1.5]).
    const double cell_px = double(options_.tile_px) / kThinCells;
    const int cx = std::clamp(static_cast<int>((px + 1 - v.gpu.tile[0]) / cell_px), 0, kThinCells - 1);
    const int cy = std::clamp(static_cast<int>((py + 1 - v.gpu.tile[1]) / cell_px), 0, kThinCells - 1);
    const std::int32_t* cell = &slot.thin_begin[static_cast<size_t>(v.thin_cells + cy * kThinCells + cx)];
    for (std::int32_t k = cell[0]; k < cell[1]; ++k) {
      const ThinFace& t = slot.thin[slot.thin_items[k]];
      if (t.x1 < px || t.x0 > px + 2 || t.y1 < py || t.y0 > py + 2 || t.face == own) continue;
      if (crosses(t.face)) return Verdict::kOccluded;
    }
    return Verdict::kVisible;
  }

  EglOptions options_;
  egl::Context context_;
  const Mesh& mesh_;
  const TriangleGrid& grid_;
  EglStats stats_;

  GLuint item_program_ = 0, gather_program_ = 0, vertex_buffer_ = 0;
  GLint loc_item_view_index_ = -1, loc_gather_pair_count_ = -1;
  GrowingBuffer samples_;
  std::array<Slot, 2> slots_;
  std::vector<float> sample_data_;
  const std::vector<Index>* own_face_ = nullptr;
  std::atomic<Index>* next_gun_ = nullptr;
  bool exhausted_ = false;
  static constexpr int kDepthCells = 32;     // image cells per side for drop_hidden_faces
  static constexpr double kThinPx = 1.05;    // see note_if_thin
  static constexpr int kThinCells = 16;      // image cells per side for bin_thin_faces
  static constexpr double kCosBend = 0.866;  // cos 30°: see decide
  static constexpr int kRefineCells = 16;    // image cells per side for bin_view_faces
  static constexpr size_t kBinFrom = 8;      // pairs to refine in a view that make binning pay
  struct EyeSample {
    double tx, ty, z;  // tangents across the axis, depth along it (mm)
  };
  std::vector<EyeSample> eye_;                       // this view's candidates
  std::vector<std::uint32_t> drawn_;                 // per face: the serial of the last view that drew it
  std::vector<Index> suspects_;                      // this view's faces that may be slivers
  std::vector<std::int64_t> unsure_;                 // this view's pairs left to the exact test
  std::vector<std::int32_t> view_bins_, view_fill_;  // bin_view_faces: CSR over kRefineCells² + 1 cells
  std::vector<Index> view_faces_;
  std::uint32_t view_serial_ = 1;
  std::array<float, kDepthCells * kDepthCells> deepest_;
};

Renderer::Renderer(const Mesh& mesh, const TriangleGrid& grid, const EglOptions& options)
    : impl_(std::make_unique<Impl>(mesh, grid, options)) {}
Renderer::~Renderer() = default;
const Context& Renderer::context() const { return impl_->context(); }
const EglStats& Renderer::stats() const { return impl_->stats(); }
void Renderer::run(const Points& gun_positions, const Points& gun_axes, const Points& sample_positions,
                   const std::vector<Index>& own_face, const PairSet& candidates, double hit_tolerance_mm,
                   std::vector<std::uint8_t>& visible, std::atomic<Index>& next_gun) {
  impl_->run(gun_positions, gun_axes, sample_positions, own_face, candidates, hit_tolerance_mm, visible, next_gun);
}

}  // namespace sprayplan::egl
