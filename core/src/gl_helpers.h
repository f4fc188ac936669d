#pragma once
// Small OpenGL helpers for the EGL backend (internal to core/): programs from source pieces,
// error checks that throw one line, growing buffers. Every call needs a current context.

#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>

#include <algorithm>
#include <cstddef>
#include <initializer_list>
#include <string>

namespace sprayplan::egl {

/// A program from a vertex and a fragment shader, each compiled from `header` (the #version
/// line) and then its pieces in order. Throws Error(kEnvironment) with the driver's first log
/// line, naming `what`, when the driver rejects either stage or the link.
GLuint link(const std::string& header, std::initializer_list<const char*> vs, std::initializer_list<const char*> fs,
            const char* what);

/// A compute program from `header` and the pieces `cs`; fails as link() does.
GLuint link_compute(const std::string& header, std::initializer_list<const char*> cs, const char* what);

/// Throws Error(kEnvironment) naming the pending GL error and `where`, if there is one.
void check_gl(const char* where);

/// Whether the current context lists the extension.
bool has_gl_extension(const char* name);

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

}  // namespace sprayplan::egl
