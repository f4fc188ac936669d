// Headless EGL: device or surfaceless display, configless and surfaceless desktop-GL context.
#include "visibility_egl_context.h"

#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GL/glext.h>

#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <string_view>
#include <vector>

#include "sprayplan/error.h"

namespace sprayplan::egl {

namespace {

bool has_extension(const char* list, std::string_view name) {
  if (!list) return false;
  std::string_view all(list);
  for (size_t pos = 0; (pos = all.find(name, pos)) != std::string_view::npos; pos += name.size()) {
    const bool starts = pos == 0 || all[pos - 1] == ' ';
    const bool ends = pos + name.size() == all.size() || all[pos + name.size()] == ' ';
    if (starts && ends) return true;
  }
  return false;
}

/// Reference counts of the displays this library initialised, by handle (eglGetPlatformDisplay
/// returns the same handle for the same arguments, so backends on one device share it).
std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}
std::map<EGLDisplay, int>& registry() {
  static std::map<EGLDisplay, int> r;
  return r;
}

/// Initialises `d` unless this process already holds it; false (and `why`) on failure.
bool acquire(EGLDisplay d, std::string* why) {
  std::lock_guard lock(registry_mutex());
  auto& r = registry();
  if (auto it = r.find(d); it != r.end()) {
    ++it->second;
    return true;
  }
  EGLint major = 0, minor = 0;
  if (!eglInitialize(d, &major, &minor)) {
    *why = "eglInitialize failed (" + last_error() + ")";
    return false;
  }
  r[d] = 1;
  return true;
}

void release(EGLDisplay d) {
  std::lock_guard lock(registry_mutex());
  auto& r = registry();
  auto it = r.find(d);
  if (it == r.end()) return;
  if (--it->second == 0) {
    eglTerminate(d);
    r.erase(it);
  }
}

std::string egl_version(EGLDisplay d) {
  const char* version = eglQueryString(d, EGL_VERSION);
  const char* vendor = eglQueryString(d, EGL_VENDOR);
  std::string s = "EGL ";
  s += version ? version : "?";
  if (vendor) s += std::string(" ") + vendor;
  return s;
}

struct Opened {
  EGLDisplay display = EGL_NO_DISPLAY;
  std::string description;
};

/// Tries the device platform; returns false with `why` when it cannot serve. Throws when the
/// caller named a device that does not exist or will not initialise (no silent fallback then).
bool open_device(const EglOptions& o, const char* client_ext, Opened& out, std::string* why) {
  if (!has_extension(client_ext, "EGL_EXT_device_enumeration") ||
      !has_extension(client_ext, "EGL_EXT_platform_device")) {
    *why = "EGL lacks EGL_EXT_device_enumeration/EGL_EXT_platform_device";
    return false;
  }
  auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto query_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
  if (!query_devices || !query_string) {
    *why = "eglQueryDevicesEXT is not available";
    return false;
  }
  EGLint count = 0;
  if (!query_devices(0, nullptr, &count) || count <= 0) {
    *why = "eglQueryDevicesEXT found no EGL device";
    if (o.device_index >= 0)
      throw environment_error("EGL device " + std::to_string(o.device_index) + " requested, but no EGL device exists");
    return false;
  }
  std::vector<EGLDeviceEXT> devices(static_cast<size_t>(count));
  query_devices(count, devices.data(), &count);
  devices.resize(static_cast<size_t>(count));
  auto is_software = [&](int i) {
    return has_extension(query_string(devices[static_cast<size_t>(i)], EGL_EXTENSIONS), "EGL_MESA_device_software");
  };
  int index = o.device_index;
  if (index >= count)
    throw environment_error("EGL device " + std::to_string(index) + " requested, but only " + std::to_string(count) +
                            " EGL device" + (count == 1 ? "" : "s") + " exist" + (count == 1 ? "s" : ""));
  if (index < 0) {
    index = 0;
    for (int i = 0; i < count; ++i)
      if (!is_software(i)) {
        index = i;
        break;
      }
  }
  EGLDisplay d = eglGetPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[static_cast<size_t>(index)], nullptr);
  std::string init_why;
  if (d == EGL_NO_DISPLAY || !acquire(d, &init_why)) {
    *why = "EGL device " + std::to_string(index) + ": " +
           (d == EGL_NO_DISPLAY ? "no display (" + last_error() + ")" : init_why);
    if (o.device_index >= 0) throw environment_error(*why);
    return false;
  }
  out.display = d;
  std::string kind = is_software(index) ? "software" : "hardware";
  const char* dev_ext = query_string(devices[static_cast<size_t>(index)], EGL_EXTENSIONS);
  if (has_extension(dev_ext, "EGL_EXT_device_drm") && !is_software(index))
    if (const char* file = query_string(devices[static_cast<size_t>(index)], EGL_DRM_DEVICE_FILE_EXT))
      kind += " " + std::string(file);
  out.description =
      egl_version(d) + ", device " + std::to_string(index) + " of " + std::to_string(count) + " (" + kind + ")";
  return true;
}

bool open_surfaceless(const char* client_ext, Opened& out, std::string* why) {
  if (!has_extension(client_ext, "EGL_MESA_platform_surfaceless")) {
    *why = "EGL lacks EGL_MESA_platform_surfaceless";
    return false;
  }
  EGLDisplay d = eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (d == EGL_NO_DISPLAY) {
    *why = "surfaceless platform: no display (" + last_error() + ")";
    return false;
  }
  std::string init_why;
  if (!acquire(d, &init_why)) {
    *why = "surfaceless platform: " + init_why;
    return false;
  }
  out.display = d;
  out.description = egl_version(d) + ", surfaceless platform";
  return true;
}

Opened open_display(const EglOptions& o) {
  std::string error;
  if (!o.validate(&error)) throw usage_error("EGL options: " + error);
  // Client extensions need EGL 1.5 or EGL_EXT_client_extensions; without them no headless
  // platform can be named (plain eglGetDisplay would look for X or Wayland).
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!client_ext) throw environment_error("no EGL display: EGL has no client extensions (" + last_error() + ")");
  Opened out;
  std::string why_device, why_surfaceless;
  using P = EglOptions::Platform;
  if (o.platform != P::kSurfaceless && open_device(o, client_ext, out, &why_device)) return out;
  if (o.platform == P::kDevice) throw environment_error("no EGL display: " + why_device);
  if (o.platform != P::kDevice && o.device_index < 0 && open_surfaceless(client_ext, out, &why_surfaceless)) return out;
  throw environment_error("no EGL display: " + (why_device.empty() ? "" : why_device + "; ") + why_surfaceless);
}

}  // namespace

std::string last_error() {
  const EGLint e = eglGetError();
  switch (e) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE:
      return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP:
      return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW:
      return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST:
      return "EGL_CONTEXT_LOST";
    default: {
      char buf[32];
      std::snprintf(buf, sizeof buf, "EGL error 0x%04x", static_cast<unsigned>(e));
      return buf;
    }
  }
}

DisplayRef::DisplayRef(const EglOptions& options) {
  Opened o = open_display(options);
  display_ = o.display;
  description_ = std::move(o.description);
}

DisplayRef::~DisplayRef() { release(display_); }

Context::Context(const EglOptions& options) : display_(options) {
  const EGLDisplay d = display_.get();
  const char* ext = eglQueryString(d, EGL_EXTENSIONS);
  if (!has_extension(ext, "EGL_KHR_surfaceless_context"))
    throw environment_error("no EGL context: " + display_.description() + " lacks EGL_KHR_surfaceless_context");
  // eglBindAPI is per thread: set it for the creation and put the caller's choice back.
  const EGLenum prev_api = eglQueryAPI();
  if (!eglBindAPI(EGL_OPENGL_API))
    throw environment_error("no EGL context: " + display_.description() + " does not offer desktop OpenGL (" +
                            last_error() + ")");
  EGLConfig config = EGL_NO_CONFIG_KHR;
  if (!has_extension(ext, "EGL_KHR_no_config_context") && !has_extension(ext, "EGL_MESA_configless_context")) {
    const EGLint want[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLint n = 0;
    if (!eglChooseConfig(d, want, &config, 1, &n) || n < 1) {
      eglBindAPI(prev_api);
      throw environment_error("no EGL context: " + display_.description() + " has no OpenGL config (" + last_error() +
                              ")");
    }
  }
  // The backend needs shader storage buffers and early fragment tests: core 4.3 or newer.
  static constexpr int kVersions[][2] = {{4, 6}, {4, 5}, {4, 4}, {4, 3}};
  std::string why;
  for (const auto& v : kVersions) {
    const EGLint attribs[] = {
        EGL_CONTEXT_MAJOR_VERSION,           v[0],    EGL_CONTEXT_MINOR_VERSION, v[1], EGL_CONTEXT_OPENGL_PROFILE_MASK,
        EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    context_ = eglCreateContext(d, config, EGL_NO_CONTEXT, attribs);
    if (context_ != EGL_NO_CONTEXT) break;
    why = last_error();
  }
  eglBindAPI(prev_api);
  if (context_ == EGL_NO_CONTEXT)
    throw environment_error("no EGL context: " + display_.description() + " gives no OpenGL 4.3 core context (" + why +
                            ")");
  try {
    Current current(*this);
    GLint major = 0, minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    auto str = [](GLenum name) {
      const auto* s = reinterpret_cast<const char*>(glGetString(name));
      return std::string(s ? s : "?");
    };
    description_ = "OpenGL " + str(GL_VERSION) + ", " + str(GL_RENDERER) + ", " + display_.description();
    if (major < 4 || (major == 4 && minor < 3))
      throw environment_error("no EGL context: need OpenGL 4.3 core, got " + description_);
  } catch (...) {
    eglDestroyContext(d, context_);
    throw;
  }
}

Context::~Context() {
  if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_.get(), context_);
}

Context::Current::Current(const Context& c)
    : prev_display_(eglGetCurrentDisplay()),
      prev_context_(eglGetCurrentContext()),
      prev_draw_(eglGetCurrentSurface(EGL_DRAW)),
      prev_read_(eglGetCurrentSurface(EGL_READ)),
      prev_api_(eglQueryAPI()) {
  eglBindAPI(EGL_OPENGL_API);
  if (!eglMakeCurrent(c.display_.get(), EGL_NO_SURFACE, EGL_NO_SURFACE, c.context_)) {
    const std::string why = last_error();
    eglBindAPI(prev_api_);
    // EGL_BAD_ACCESS: the context is current on another thread — the one-thread-at-a-time rule
    // was broken; say so rather than render into someone else's state.
    throw environment_error("EGL: cannot make the visibility context current (" + why + ")");
  }
  display_ = c.display_.get();
}

Context::Current::~Current() {
  if (prev_context_ != EGL_NO_CONTEXT) {
    eglBindAPI(prev_api_);
    eglMakeCurrent(prev_display_, prev_draw_, prev_read_, prev_context_);
  } else {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglBindAPI(prev_api_);
  }
}

}  // namespace sprayplan::egl
