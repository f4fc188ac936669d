#pragma once
// A headless EGL display and desktop-GL core context for the EGL visibility backend (internal).

#include <EGL/egl.h>

#include <string>

#include "sprayplan/visibility_egl.h"

namespace sprayplan::egl {

/// The process-wide EGL display for the chosen platform/device, initialised on first use and
/// terminated when the last holder lets go (eglTerminate is not reference counted by EGL
/// itself: one backend's destructor must not pull the display from under another's context).
class DisplayRef {
 public:
  /// Throws Error(kEnvironment) with one line when no display can be had.
  explicit DisplayRef(const EglOptions& options);
  ~DisplayRef();
  DisplayRef(const DisplayRef&) = delete;
  DisplayRef& operator=(const DisplayRef&) = delete;

  EGLDisplay get() const { return display_; }
  const std::string& description() const { return description_; }  // "EGL 1.5 Mesa Project, device 0 of 1 (software)"

 private:
  EGLDisplay display_ = EGL_NO_DISPLAY;
  std::string description_;
};

/// An OpenGL ≥ 4.3 core context without a surface, owned by one backend.
class Context {
 public:
  /// Throws Error(kEnvironment) with one line when no context can be had.
  explicit Context(const EglOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  /// Makes the context current on this thread for the scope and restores whatever context (of
  /// any display) was current before.
  class Current {
   public:
    explicit Current(const Context& context);
    ~Current();
    Current(const Current&) = delete;
    Current& operator=(const Current&) = delete;

   private:
    EGLDisplay display_ = EGL_NO_DISPLAY;
    EGLDisplay prev_display_;
    EGLContext prev_context_;
    EGLSurface prev_draw_, prev_read_;
    EGLenum prev_api_;
  };

  /// "OpenGL 4.5 (Core Profile) Mesa 22.3.6, llvmpipe (LLVM 15.0.6, 256 bits), EGL 1.5 ...".
  const std::string& description() const { return description_; }

 private:
  DisplayRef display_;
  EGLContext context_ = EGL_NO_CONTEXT;
  std::string description_;
};

/// The one-line name of the last EGL error on this thread, e.g. "EGL_BAD_MATCH".
std::string last_error();

}  // namespace sprayplan::egl
