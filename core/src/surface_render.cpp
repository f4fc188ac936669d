// Off-screen pictures of a field on the mesh (surface_render.h).
#include "sprayplan/surface_render.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "gl_helpers.h"
#include "sprayplan/error.h"
#include "visibility_egl_context.h"

namespace sprayplan {

namespace {

constexpr const char* kVertex = R"(
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in float value;
layout(location = 3) in vec2 flags;
uniform mat4 view_proj;
flat out vec3 v_normal;
out float v_value;
out vec2 v_flags;
void main() {
  v_normal = normal;
  v_value = value;
  v_flags = flags;
  gl_Position = view_proj * vec4(position, 1.0);
}
)";

// mode 0: classes (bounds, colours), 1: continuous over [lo, hi] (colours evenly spaced),
// 2: categories (the value is the index, colours in turn).
constexpr const char* kFragment = R"(
flat in vec3 v_normal;
in float v_value;
in vec2 v_flags;
uniform int mode;
uniform int n_bounds;
uniform float bounds[32];
uniform int n_colours;
uniform vec3 colours[33];
uniform float lo;
uniform float hi;
uniform vec3 unreachable_colour;
uniform vec3 masked_colour;
uniform vec3 back_colour;
uniform vec3 light;
layout(location = 0) out vec4 colour;
void main() {
  vec3 c;
  if (!gl_FrontFacing) {
    c = back_colour;
  } else if (v_flags.y >= 0.5) {
    c = masked_colour;
  } else if (v_flags.x >= 0.5) {
    c = unreachable_colour;
  } else if (mode == 0) {
    int k = 0;
    while (k < n_bounds && v_value >= bounds[k]) ++k;
    c = colours[k];
  } else if (mode == 1) {
    float t = clamp((v_value - lo) / (hi - lo), 0.0, 1.0) * float(n_colours - 1);
    int k = min(int(t), n_colours - 2);
    c = mix(colours[k], colours[k + 1], t - float(k));
  } else {
    c = colours[int(v_value + 0.5) % n_colours];
  }
  float shade = 0.6 + 0.4 * abs(dot(normalize(v_normal), light));
  colour = vec4(c * shade, 1.0);
}
)";

struct Basis {
  Eigen::Vector3d right, up, toward;
};

Basis basis(const SurfaceView& v) {
  Basis b;
  b.toward = v.toward_camera.normalized();
  Eigen::Vector3d up = v.up - v.up.dot(b.toward) * b.toward;
  if (up.norm() < 1e-9) up = b.toward.unitOrthogonal();
  b.up = up.normalized();
  b.right = b.up.cross(b.toward);
  return b;
}

Eigen::Vector3f rgbf(const Rgb& c) { return Eigen::Vector3f(c[0], c[1], c[2]) / 255.0f; }

}  // namespace

Eigen::Vector2d SurfaceView::pixel(const Eigen::Vector3d& p, int width, int height) const {
  const Basis b = basis(*this);
  const double half_h = half_width_mm * height / width;
  const Eigen::Vector3d d = p - centre;
  return {(d.dot(b.right) / half_width_mm + 1) * 0.5 * width, (1 - d.dot(b.up) / half_h) * 0.5 * height};
}

bool SurfaceRenderOptions::validate(std::string* error) const {
  std::ostringstream why;
  if (width_px < 16 || width_px > 4096)
    why << "width_px must lie in [16, 4096], got " << width_px;
  else if (height_px < 16 || height_px > 4096)
    why << "height_px must lie in [16, 4096], got " << height_px;
  std::string e;
  if (why.str().empty() && !egl.validate(&e)) why << "egl: " << e;
  if (error) *error = why.str();
  return why.str().empty();
}

std::vector<SurfaceView> overview_views(const Mesh& mesh, int width_px, int height_px) {
  std::vector<SurfaceView> views;
  if (mesh.num_vertices() == 0) return views;
  const Eigen::Vector3d mean = mesh.vertices.colwise().mean().transpose();
  const Eigen::MatrixXd centred = mesh.vertices.rowwise() - mean.transpose();
  const Eigen::Matrix3d cov = centred.transpose() * centred / std::max<double>(1, mesh.num_vertices());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);  // ascending eigenvalues
  Eigen::Vector3d thin = eig.eigenvectors().col(0), mid = eig.eigenvectors().col(1),
                  longest = eig.eigenvectors().col(2);
  // The side the surface faces on average (area-weighted normals); +thin when that is nil.
  const Points n = face_normals(mesh);
  const Eigen::VectorXd a = face_areas(mesh);
  const Eigen::Vector3d facing = (n.array().colwise() * a.array()).colwise().sum().transpose();
  if (facing.dot(thin) < 0) thin = -thin;
  if (mid.cross(thin).dot(longest) < 0) mid = -mid;  // a right-handed image: longest to the right
  const double aspect = static_cast<double>(width_px) / height_px;
  auto fit = [&](const std::string& name, const Eigen::Vector3d& toward, const Eigen::Vector3d& up) {
    SurfaceView v;
    v.name = name;
    v.toward_camera = toward.normalized();
    v.up = up;
    const Basis b = basis(v);
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (Index i = 0; i < mesh.num_vertices(); ++i) {
      const Eigen::Vector3d p = mesh.vertices.row(i).transpose();
      x0 = std::min(x0, p.dot(b.right)), x1 = std::max(x1, p.dot(b.right));
      y0 = std::min(y0, p.dot(b.up)), y1 = std::max(y1, p.dot(b.up));
    }
    const Eigen::Vector3d c = mean - mean.dot(b.right) * b.right - mean.dot(b.up) * b.up;
    v.centre = c + 0.5 * (x0 + x1) * b.right + 0.5 * (y0 + y1) * b.up;
    v.half_width_mm = 0.53 * std::max({x1 - x0, (y1 - y0) * aspect, 1e-6});
    views.push_back(v);
  };
  fit("front", thin, mid);
  const double tilt = 40 * 3.14159265358979323846 / 180;
  fit("oblique", std::cos(tilt) * thin - std::sin(tilt) * mid, std::sin(tilt) * thin + std::cos(tilt) * mid);
  fit("back", -thin, mid);
  return views;
}

struct SurfaceRenderer::Impl {
  SurfaceRenderOptions options;
  egl::Context context;
  Eigen::Vector3d origin;
  Points vertices;  // the mesh's, for the depth range of each view
  Triangles faces;
  GLuint program = 0, vao = 0, fbo = 0, colour_rb = 0, depth_rb = 0;
  GLuint geometry_vbo = 0, value_vbo = 0, flags_vbo = 0;
  GLsizei corners = 0;

  Impl(const Mesh& mesh, const SurfaceRenderOptions& o) : options(o), context(o.egl) {
    egl::Context::Current current(context);
    origin =
        mesh.num_vertices() > 0 ? Eigen::Vector3d(mesh.vertices.colwise().mean().transpose()) : Eigen::Vector3d::Zero();
    vertices = mesh.vertices;
    faces = mesh.faces;
    program = egl::link("#version 430 core\n", {kVertex}, {kFragment}, "surface picture");
    const Points fn = face_normals(mesh);
    corners = static_cast<GLsizei>(3 * mesh.num_faces());
    // Corners in face order: position (relative to the mean, float is then ample) and the face
    // normal, 6 floats each.
    std::vector<float> geo(static_cast<size_t>(corners) * 6);
    for (Index f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        float* g = &geo[(static_cast<size_t>(f) * 3 + k) * 6];
        for (int c = 0; c < 3; ++c) {
          g[c] = static_cast<float>(mesh.vertices(mesh.faces(f, k), c) - origin[c]);
          g[3 + c] = static_cast<float>(fn(f, c));
        }
      }
    glGenVertexArrays(1, &vao);
    glBindVertexArray(vao);
    glGenBuffers(1, &geometry_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, geometry_vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(geo.size() * sizeof(float)), geo.data(), GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
    glEnableVertexAttribArray(1);
    // GL takes an offset into the bound buffer as a pointer.
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                          reinterpret_cast<void*>(3 * sizeof(float)));  // NOLINT(performance-no-int-to-ptr)
    glGenBuffers(1, &value_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, value_vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(corners * sizeof(float)), nullptr, GL_DYNAMIC_DRAW);
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, 0, nullptr);
    glGenBuffers(1, &flags_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, flags_vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(corners * 2 * sizeof(float)), nullptr, GL_DYNAMIC_DRAW);
    glEnableVertexAttribArray(3);
    glVertexAttribPointer(3, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
    glBindVertexArray(0);
    const int w = 2 * o.width_px, h = 2 * o.height_px;
    glGenRenderbuffers(1, &colour_rb);
    glBindRenderbuffer(GL_RENDERBUFFER, colour_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
    glGenRenderbuffers(1, &depth_rb);
    glBindRenderbuffer(GL_RENDERBUFFER, depth_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_rb);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw environment_error("surface picture: the framebuffer (RGBA8 + depth 24) is incomplete");
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    egl::check_gl("surface picture set-up");
  }

  ~Impl() {
    egl::Context::Current current(context);
    glDeleteFramebuffers(1, &fbo);
    glDeleteRenderbuffers(1, &colour_rb);
    glDeleteRenderbuffers(1, &depth_rb);
    glDeleteBuffers(1, &geometry_vbo);
    glDeleteBuffers(1, &value_vbo);
    glDeleteBuffers(1, &flags_vbo);
    glDeleteVertexArrays(1, &vao);
    glDeleteProgram(program);
  }

  Image draw(const std::vector<float>& value, const std::vector<float>& flags, int mode,
             const std::vector<Rgb>& colours, const std::vector<double>& bounds, double lo, double hi,
             const SurfaceView& view) {
    egl::Context::Current current(context);
    const int w = 2 * options.width_px, h = 2 * options.height_px;
    const Basis b = basis(view);
    const Eigen::Vector3d c = view.centre - origin;
    double z0 = 1e300, z1 = -1e300;
    for (Index i = 0; i < vertices.rows(); ++i) {
      const double z = (vertices.row(i).transpose() - view.centre).dot(b.toward);
      z0 = std::min(z0, z), z1 = std::max(z1, z);
    }
    z1 = std::min(z1, view.clip_front_mm);
    if (!(z1 > z0)) z1 = z0 + 1;
    const double pad = 0.01 * (z1 - z0) + 1e-3;
    z0 -= pad, z1 += view.clip_front_mm < 1e300 ? 0 : pad;
    const double hw = view.half_width_mm, hh = view.half_width_mm * options.height_px / options.width_px;
    const double dz = z1 - z0;
    Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
    m.row(0) << (b.right / hw).cast<float>().transpose(), static_cast<float>(-b.right.dot(c) / hw);
    m.row(1) << (b.up / hh).cast<float>().transpose(), static_cast<float>(-b.up.dot(c) / hh);
    m.row(2) << (-2 * b.toward / dz).cast<float>().transpose(),
        static_cast<float>(-1 + 2 * (b.toward.dot(c) + z1) / dz);
    m.row(3) << 0, 0, 0, 1;

    glBindBuffer(GL_ARRAY_BUFFER, value_vbo);
    glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(value.size() * sizeof(float)), value.data());
    glBindBuffer(GL_ARRAY_BUFFER, flags_vbo);
    glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(flags.size() * sizeof(float)), flags.data());
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glViewport(0, 0, w, h);
    const Eigen::Vector3f bg = rgbf(kBackgroundColour);
    glClearColor(bg.x(), bg.y(), bg.z(), 1);
    glClearDepth(1);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glUseProgram(program);
    auto loc = [&](const char* name) { return glGetUniformLocation(program, name); };
    glUniformMatrix4fv(loc("view_proj"), 1, GL_FALSE, m.data());  // Eigen is column-major, as GL
    glUniform1i(loc("mode"), mode);
    std::vector<float> bf(bounds.begin(), bounds.end());
    std::vector<float> cf;
    for (const Rgb& col : colours) {
      const Eigen::Vector3f v = rgbf(col);
      cf.insert(cf.end(), {v.x(), v.y(), v.z()});
    }
    glUniform1i(loc("n_bounds"), static_cast<GLint>(bf.size()));
    if (!bf.empty()) glUniform1fv(loc("bounds"), static_cast<GLsizei>(bf.size()), bf.data());
    glUniform1i(loc("n_colours"), static_cast<GLint>(colours.size()));
    glUniform3fv(loc("colours"), static_cast<GLsizei>(colours.size()), cf.data());
    glUniform1f(loc("lo"), static_cast<float>(lo));
    glUniform1f(loc("hi"), static_cast<float>(hi));
    const Eigen::Vector3f un = rgbf(kUnreachableColour), ma = rgbf(kMaskedColour), ba = rgbf(kBackSideColour);
    glUniform3f(loc("unreachable_colour"), un.x(), un.y(), un.z());
    glUniform3f(loc("masked_colour"), ma.x(), ma.y(), ma.z());
    glUniform3f(loc("back_colour"), ba.x(), ba.y(), ba.z());
    const Eigen::Vector3f light = b.toward.cast<float>();
    glUniform3f(loc("light"), light.x(), light.y(), light.z());
    glBindVertexArray(vao);
    glDrawArrays(GL_TRIANGLES, 0, corners);
    glBindVertexArray(0);
    std::vector<std::uint8_t> px(static_cast<size_t>(w) * h * 4);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    egl::check_gl("surface picture");
    // 2 × 2 box filter; GL's rows run bottom to top.
    Image im(options.width_px, options.height_px, kBackgroundColour);
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) {
        Rgb out{};
        for (int ch = 0; ch < 3; ++ch) {
          int sum = 0;
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              const int gy = h - 1 - (2 * y + dy);
              sum += px[(static_cast<size_t>(gy) * w + 2 * x + dx) * 4 + ch];
            }
          out[ch] = static_cast<std::uint8_t>((sum + 2) / 4);
        }
        im.set(x, y, out);
      }
    return im;
  }
};

SurfaceRenderer::SurfaceRenderer(const Mesh& mesh, const SurfaceRenderOptions& options) {
  std::string why;
  if (!options.validate(&why)) throw usage_error("invalid surface picture options: " + why);
  impl_ = std::make_unique<Impl>(mesh, options);
}

SurfaceRenderer::~SurfaceRenderer() = default;

const std::string& SurfaceRenderer::description() const { return impl_->context.description(); }

Image SurfaceRenderer::render(const Eigen::VectorXd& value, const std::vector<std::uint8_t>& unreachable,
                              const std::vector<std::uint8_t>& masked, const ColourScale& scale,
                              const SurfaceView& view) {
  const Triangles& f = impl_->faces;
  const Index nv = static_cast<Index>(impl_->vertices.rows());
  if (value.size() != nv || (!unreachable.empty() && static_cast<Index>(unreachable.size()) != nv) ||
      (!masked.empty() && static_cast<Index>(masked.size()) != nv))
    throw usage_error("surface picture: one value and flag per vertex needed");
  if (scale.colours.size() > 33 || scale.bounds.size() > 32 || (!scale.classes && scale.colours.size() < 2))
    throw usage_error("surface picture: colour scale '" + scale.name + "' has too many or too few colours");
  std::vector<float> v(static_cast<size_t>(impl_->corners)), fl(2 * v.size());
  for (Index t = 0; t < f.rows(); ++t)
    for (int k = 0; k < 3; ++k) {
      const Index i = f(t, k);
      const size_t c = static_cast<size_t>(t) * 3 + k;
      v[c] = static_cast<float>(value[i]);
      fl[2 * c] = unreachable.empty() ? 0.0f : unreachable[static_cast<size_t>(i)];
      fl[2 * c + 1] = masked.empty() ? 0.0f : masked[static_cast<size_t>(i)];
    }
  return impl_->draw(v, fl, scale.classes ? 0 : 1, scale.colours, scale.bounds, scale.lo, scale.hi, view);
}

Image SurfaceRenderer::render_categories(const std::vector<Index>& face_category, const SurfaceView& view) {
  if (static_cast<Index>(face_category.size()) != impl_->faces.rows())
    throw usage_error("surface picture: one category per face needed");
  std::vector<float> v(static_cast<size_t>(impl_->corners)), fl(2 * v.size(), 0.0f);
  for (size_t t = 0; t < face_category.size(); ++t)
    for (int k = 0; k < 3; ++k) v[3 * t + k] = static_cast<float>(std::max<Index>(0, face_category[t]));
  return impl_->draw(v, fl, 2, category_colours(), {}, 0, 1, view);
}

}  // namespace sprayplan
