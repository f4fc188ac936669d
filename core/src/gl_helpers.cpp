#include "gl_helpers.h"

#include <vector>

#include "sprayplan/error.h"

namespace sprayplan::egl {

namespace {

/// How to ask a shader or a program for its status and its log, and to delete it.
struct StatusQuery {
  void (*get)(GLuint, GLenum, GLint*);
  void (*log)(GLuint, GLsizei, GLsizei*, GLchar*);
  void (*remove)(GLuint);
};
constexpr StatusQuery kShader{glGetShaderiv, glGetShaderInfoLog, glDeleteShader};
constexpr StatusQuery kProgram{glGetProgramiv, glGetProgramInfoLog, glDeleteProgram};

/// Unless `status` is set on `object`: deletes it and throws the first line of its log.
void require(GLuint object, GLenum status, const StatusQuery& q, const std::string& what) {
  GLint ok = 0;
  q.get(object, status, &ok);
  if (ok) return;
  char log[512] = {};
  q.log(object, sizeof log - 1, nullptr, log);
  q.remove(object);
  const std::string line(log);
  throw environment_error("EGL visibility: " + what + ": " + line.substr(0, line.find('\n')));
}

/// Compiles `header` (the #version line and whatever must follow it), then `sources` in order.
GLuint compile(GLenum type, const std::string& header, std::initializer_list<const char*> sources, const char* what) {
  const GLuint s = glCreateShader(type);
  std::vector<const char*> parts{header.c_str()};
  parts.insert(parts.end(), sources.begin(), sources.end());
  glShaderSource(s, static_cast<GLsizei>(parts.size()), parts.data(), nullptr);
  glCompileShader(s);
  require(s, GL_COMPILE_STATUS, kShader, std::string("the driver rejected the ") + what + " shader");
  return s;
}

/// Links the compiled stages into a program; the shaders are freed with it.
GLuint link_stages(std::initializer_list<GLuint> stages, const char* what) {
  const GLuint p = glCreateProgram();
  for (GLuint s : stages) glAttachShader(p, s);
  glLinkProgram(p);
  for (GLuint s : stages) glDeleteShader(s);  // flagged; freed with the program
  require(p, GL_LINK_STATUS, kProgram, std::string("the driver cannot link the ") + what + " program");
  return p;
}

}  // namespace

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
  return link_stages({v, f}, what);
}

GLuint link_compute(const std::string& header, std::initializer_list<const char*> cs, const char* what) {
  return link_stages({compile(GL_COMPUTE_SHADER, header, cs, what)}, what);
}

namespace {

std::string gl_error_name(GLenum e) {
  switch (e) {
    case GL_INVALID_ENUM:
      return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE:
      return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION:
      return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION:
      return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY:
      return "GL_OUT_OF_MEMORY";
    default:
      return "GL error " + std::to_string(e);
  }
}

}  // namespace

void check_gl(const char* where) {
  const GLenum e = glGetError();
  if (e == GL_NO_ERROR) return;
  while (glGetError() != GL_NO_ERROR) {
  }
  throw environment_error(std::string("EGL visibility: ") + gl_error_name(e) + " " + where);
}

bool has_gl_extension(const char* name) {
  GLint n = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &n);
  for (GLint i = 0; i < n; ++i)
    if (const auto* e = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
        e && std::string_view(e) == name)
      return true;
  return false;
}

}  // namespace sprayplan::egl
