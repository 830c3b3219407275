#include "host/render/gl_context.hpp"

#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include <epoxy/egl.h>
#include <spdlog/spdlog.h>

namespace vvs::render {
namespace {

// The GlContext current on this thread (the thread rule allows one), so that a second
// one cannot silently take the thread from the first.
thread_local const GlContext* t_current = nullptr;

constexpr int kNeedMajor = 4;
constexpr int kNeedMinor = 5;

const char* egl_error_name(EGLint error) {
  switch (error) {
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
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CURRENT_SURFACE:
      return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_NATIVE_PIXMAP:
      return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW:
      return "EGL_BAD_NATIVE_WINDOW";
    case EGL_CONTEXT_LOST:
      return "EGL_CONTEXT_LOST";
    case EGL_BAD_DEVICE_EXT:
      return "EGL_BAD_DEVICE_EXT";
    default:
      return "unknown EGL error";
  }
}

std::string last_egl_error() {
  return egl_error_name(eglGetError());
}

// Whole-token match in a space-separated extension string.
bool has_token(const char* list, std::string_view token) {
  if (list == nullptr) return false;
  std::string_view rest(list);
  while (!rest.empty()) {
    const auto start = rest.find_first_not_of(' ');
    if (start == std::string_view::npos) break;
    rest.remove_prefix(start);
    const auto end = rest.find(' ');
    if (rest.substr(0, end) == token) return true;
    if (end == std::string_view::npos) break;
    rest.remove_prefix(end);
  }
  return false;
}

std::string egl_string(EGLDisplay display, EGLint name) {
  const char* s = eglQueryString(display, name);
  return s != nullptr ? s : "";
}

std::string gl_string(GLenum name) {
  const auto* s = glGetString(name);
  return s != nullptr ? reinterpret_cast<const char*>(s) : "";
}

// EGL displays are per (platform, native display): two GlContexts on one device share
// the EGLDisplay, and eglTerminate would pull it from under the other. Count users;
// terminate with the last.
class DisplayUsers {
 public:
  // eglInitialize (a no-op past the first) and one more user; false if it failed.
  bool acquire(EGLDisplay display, EGLint& major, EGLint& minor) {
    const std::lock_guard lock(mutex_);
    if (eglInitialize(display, &major, &minor) != EGL_TRUE) return false;
    ++users_[display];
    return true;
  }
  void release(EGLDisplay display) {
    const std::lock_guard lock(mutex_);
    const auto it = users_.find(display);
    if (it == users_.end()) return;
    if (--it->second == 0) {
      users_.erase(it);
      eglTerminate(display);
    }
  }

 private:
  std::mutex mutex_;
  std::map<EGLDisplay, int> users_;
};

DisplayUsers& display_users() {
  static DisplayUsers users;  // never destroyed before the contexts: function-local static
  return users;
}

// One attempt on one EGL display, cleaned up unless commit() is called.
class Attempt {
 public:
  Attempt() = default;
  Attempt(const Attempt&) = delete;
  Attempt& operator=(const Attempt&) = delete;
  ~Attempt() {
    if (context_ != EGL_NO_CONTEXT) {
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(display_, context_);
    }
    if (acquired_) display_users().release(display_);
  }

  // Initialises `display`, creates a 4.5 core context and makes it current. Throws
  // std::runtime_error (without the platform name: the caller adds it).
  void run(EGLDisplay display, bool debug, GlInfo& info) {
    display_ = display;
    EGLint major = 0;
    EGLint minor = 0;
    if (!display_users().acquire(display, major, minor))
      throw std::runtime_error("eglInitialize failed with " + last_egl_error());
    acquired_ = true;
    info.egl_major = major;
    info.egl_minor = minor;
    info.egl_vendor = egl_string(display, EGL_VENDOR);
    info.egl_version = egl_string(display, EGL_VERSION);

    const char* extensions = eglQueryString(display, EGL_EXTENSIONS);
    if (!has_token(extensions, "EGL_KHR_surfaceless_context"))
      throw std::runtime_error("the display lacks EGL_KHR_surfaceless_context (" + info.egl_vendor +
                               " " + info.egl_version + ")");
    const bool egl15 = major > 1 || (major == 1 && minor >= 5);
    if (!egl15 && !has_token(extensions, "EGL_KHR_create_context"))
      throw std::runtime_error(
          "the display lacks EGL 1.5 and EGL_KHR_create_context: "
          "cannot ask for a core profile");
    // eglBindAPI is per thread; the default is OpenGL ES.
    if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE)
      throw std::runtime_error("eglBindAPI(EGL_OPENGL_API) failed with " + last_egl_error() +
                               ": no desktop OpenGL in this EGL");

    // No surface is ever made (FBOs only), so any surface type will do.
    const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, 0,
                                     EGL_NONE};
    EGLConfig config = nullptr;
    EGLint configs = 0;
    if (eglChooseConfig(display, config_attribs, &config, 1, &configs) != EGL_TRUE)
      throw std::runtime_error("eglChooseConfig failed with " + last_egl_error());
    if (configs < 1) throw std::runtime_error("no EGLConfig with EGL_OPENGL_BIT");

    const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION_KHR,
                                      kNeedMajor,
                                      EGL_CONTEXT_MINOR_VERSION_KHR,
                                      kNeedMinor,
                                      EGL_CONTEXT_OPENGL_PROFILE_MASK_KHR,
                                      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT_KHR,
                                      EGL_CONTEXT_FLAGS_KHR,
                                      debug ? EGL_CONTEXT_OPENGL_DEBUG_BIT_KHR : 0,
                                      EGL_NONE};
    context_ = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attribs);
    if (context_ == EGL_NO_CONTEXT) {
      const std::string error = last_egl_error();
      // Say what the driver does offer: make the best core context it will give.
      const std::string got = probe_version(display, config);
      if (!got.empty()) throw std::runtime_error("needs OpenGL 4.5 core, got " + got);
      throw std::runtime_error("eglCreateContext (OpenGL 4.5 core) failed with " + error);
    }
    if (eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context_) != EGL_TRUE)
      throw std::runtime_error("eglMakeCurrent (surfaceless) failed with " + last_egl_error());

    info.gl_vendor = gl_string(GL_VENDOR);
    info.gl_renderer = gl_string(GL_RENDERER);
    info.gl_version = gl_string(GL_VERSION);
    info.glsl_version = gl_string(GL_SHADING_LANGUAGE_VERSION);
    glGetIntegerv(GL_MAJOR_VERSION, &info.gl_major);
    glGetIntegerv(GL_MINOR_VERSION, &info.gl_minor);
    if (info.gl_major < kNeedMajor || (info.gl_major == kNeedMajor && info.gl_minor < kNeedMinor))
      throw std::runtime_error("needs OpenGL 4.5 core, got " + std::to_string(info.gl_major) + "." +
                               std::to_string(info.gl_minor) + " from " + info.gl_renderer);
    GLint mask = 0;
    glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &mask);
    info.core_profile = (mask & GL_CONTEXT_CORE_PROFILE_BIT) != 0;
    GLint flags = 0;
    glGetIntegerv(GL_CONTEXT_FLAGS, &flags);
    info.debug_context = (flags & GL_CONTEXT_FLAG_DEBUG_BIT) != 0;
    info.compute_shaders = info.gl_major > 4 || (info.gl_major == 4 && info.gl_minor >= 3) ||
                           epoxy_has_gl_extension("GL_ARB_compute_shader");
    if (info.compute_shaders)
      glGetIntegerv(GL_MAX_COMPUTE_WORK_GROUP_INVOCATIONS, &info.max_compute_invocations);
    if (glGetError() != GL_NO_ERROR)
      throw std::runtime_error("querying the context's version and limits raised a GL error");
  }

  // Hands the context and the display use over to the GlContext.
  std::pair<EGLDisplay, EGLContext> commit() {
    acquired_ = false;
    return {display_, std::exchange(context_, EGL_NO_CONTEXT)};
  }

 private:
  // "X.Y from RENDERER" of the best core (else any) context, or "" if none can be made.
  static std::string probe_version(EGLDisplay display, EGLConfig config) {
    const EGLint core[] = {EGL_CONTEXT_MAJOR_VERSION_KHR,
                           3,
                           EGL_CONTEXT_MINOR_VERSION_KHR,
                           2,
                           EGL_CONTEXT_OPENGL_PROFILE_MASK_KHR,
                           EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT_KHR,
                           EGL_NONE};
    EGLContext probe = eglCreateContext(display, config, EGL_NO_CONTEXT, core);
    if (probe == EGL_NO_CONTEXT) probe = eglCreateContext(display, config, EGL_NO_CONTEXT, nullptr);
    if (probe == EGL_NO_CONTEXT) return {};
    std::string got;
    if (eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, probe) == EGL_TRUE) {
      // GL_MAJOR_VERSION needs 3.0; the string is always there ("3.3 (Core Profile) Mesa").
      const std::string version = gl_string(GL_VERSION);
      got = version.substr(0, version.find(' ')) + " from " + gl_string(GL_RENDERER);
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
    eglDestroyContext(display, probe);
    return got;
  }

  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  bool acquired_ = false;
};

struct Created {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  GlInfo info;
};

const char* client_extensions() {
  // Needs EGL_EXT_client_extensions; null (with EGL_BAD_DISPLAY) without it.
  const char* list = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  eglGetError();  // clear the error a missing EGL_EXT_client_extensions leaves
  return list;
}

bool has_platform_base(const char* client) {
  return has_token(client, "EGL_EXT_platform_base");
}

std::string device_description(EGLDeviceEXT device, const char* client) {
  if (!has_token(client, "EGL_EXT_device_query")) return {};
  const char* extensions = eglQueryDeviceStringEXT(device, EGL_EXTENSIONS);
  if (has_token(extensions, "EGL_EXT_device_drm")) {
    const char* file = eglQueryDeviceStringEXT(device, EGL_DRM_DEVICE_FILE_EXT);
    if (file != nullptr) return file;
  }
  if (has_token(extensions, "EGL_MESA_device_software")) return "software (Mesa)";
  return extensions != nullptr ? extensions : "";
}

constexpr const char* kDeviceName = "EGL device platform (EGL_EXT_platform_device)";
constexpr const char* kSurfacelessName = "EGL surfaceless platform (EGL_MESA_platform_surfaceless)";

Created create_on_device(std::optional<int> index, bool debug) {
  const auto fail = [](const std::string& what) {
    return std::runtime_error(std::string(kDeviceName) + ": " + what);
  };
  const char* client = client_extensions();
  if (client == nullptr) throw fail("EGL has no client extensions (EGL_EXT_client_extensions)");
  for (const char* needed :
       {"EGL_EXT_platform_base", "EGL_EXT_platform_device", "EGL_EXT_device_enumeration"}) {
    // EGL_EXT_device_base is the older name for enumeration + query together.
    if (!has_token(client, needed) && !(std::string_view(needed) == "EGL_EXT_device_enumeration" &&
                                        has_token(client, "EGL_EXT_device_base")))
      throw fail(std::string("EGL lacks the client extension ") + needed);
  }
  EGLint count = 0;
  if (eglQueryDevicesEXT(0, nullptr, &count) != EGL_TRUE)
    throw fail("eglQueryDevicesEXT failed with " + last_egl_error());
  if (count < 1) throw fail("no EGL devices found");
  std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
  if (eglQueryDevicesEXT(count, devices.data(), &count) != EGL_TRUE)
    throw fail("eglQueryDevicesEXT failed with " + last_egl_error());
  devices.resize(static_cast<std::size_t>(count));
  if (index && (*index < 0 || *index >= count))
    throw fail("device index " + std::to_string(*index) + " out of range: " +
               std::to_string(count) + " device(s) found (0.." + std::to_string(count - 1) + ")");

  // The first device that yields a working 4.5 context (a machine may list a software
  // device or a GPU this user may not open next to the one that works).
  std::string failures;
  for (int i = index.value_or(0); i < (index ? *index + 1 : count); ++i) {
    const auto device = devices[static_cast<std::size_t>(i)];
    const std::string description = device_description(device, client);
    try {
      const EGLDisplay display = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, device, nullptr);
      if (display == EGL_NO_DISPLAY)
        throw std::runtime_error("no EGL display for it (" + last_egl_error() + ")");
      Attempt attempt;
      Created created;
      attempt.run(display, debug, created.info);
      std::tie(created.display, created.context) = attempt.commit();
      created.info.platform = EglPlatform::device;
      created.info.device_index = i;
      created.info.device_count = count;
      created.info.device_description = description;
      return created;
    } catch (const std::runtime_error& e) {
      if (!failures.empty()) failures += "; ";
      failures += "device " + std::to_string(i) +
                  (description.empty() ? "" : " (" + description + ")") + ": " + e.what();
    }
  }
  throw fail(index ? failures
                   : "none of " + std::to_string(count) + " device(s) works: " + failures);
}

Created create_surfaceless(bool debug) {
  const auto fail = [](const std::string& what) {
    return std::runtime_error(std::string(kSurfacelessName) + ": " + what);
  };
  const char* client = client_extensions();
  if (client == nullptr) throw fail("EGL has no client extensions (EGL_EXT_client_extensions)");
  if (!has_platform_base(client))
    throw fail("EGL lacks the client extension EGL_EXT_platform_base");
  if (!has_token(client, "EGL_MESA_platform_surfaceless"))
    throw fail("EGL lacks the client extension EGL_MESA_platform_surfaceless");
  const EGLDisplay display =
      eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (display == EGL_NO_DISPLAY) throw fail("no EGL display (" + last_egl_error() + ")");
  try {
    Attempt attempt;
    Created created;
    attempt.run(display, debug, created.info);
    std::tie(created.display, created.context) = attempt.commit();
    created.info.platform = EglPlatform::surfaceless;
    return created;
  } catch (const std::runtime_error& e) {
    throw fail(e.what());
  }
}

Created create(const GlContextOptions& options) {
  switch (options.platform) {
    case EglPlatform::device:
      return create_on_device(options.device_index, options.debug_context);
    case EglPlatform::surfaceless:
      if (options.device_index)
        throw std::invalid_argument(
            "a device index needs the EGL platform 'device' or 'auto', not 'surfaceless'");
      return create_surfaceless(options.debug_context);
    case EglPlatform::automatic:
      break;
  }
  std::string device_error;
  try {
    return create_on_device(options.device_index, options.debug_context);
  } catch (const std::runtime_error& e) {
    device_error = e.what();
  }
  try {
    Created created = create_surfaceless(options.debug_context);
    spdlog::debug("{}; using the surfaceless platform", device_error);
    return created;
  } catch (const std::runtime_error& e) {
    throw std::runtime_error("no usable headless OpenGL 4.5 context: " + device_error + "; " +
                             e.what());
  }
}

}  // namespace

EglPlatform parse_egl_platform(std::string_view name) {
  if (name == "auto") return EglPlatform::automatic;
  if (name == "device") return EglPlatform::device;
  if (name == "surfaceless") return EglPlatform::surfaceless;
  throw std::invalid_argument("EGL platform '" + std::string(name) +
                              "': expected auto, device or surfaceless");
}

std::string_view to_string(EglPlatform platform) {
  switch (platform) {
    case EglPlatform::automatic:
      return "auto";
    case EglPlatform::device:
      return "device";
    case EglPlatform::surfaceless:
      return "surfaceless";
  }
  return "?";
}

std::string describe(const GlInfo& info) {
  std::ostringstream out;
  out << "platform: " << to_string(info.platform) << '\n';
  if (info.platform == EglPlatform::device) {
    out << "device: " << info.device_index << " of " << info.device_count;
    if (!info.device_description.empty()) out << " (" << info.device_description << ')';
    out << '\n';
  }
  out << "EGL vendor: " << info.egl_vendor << '\n'
      << "EGL version: " << info.egl_version << " (initialised as " << info.egl_major << '.'
      << info.egl_minor << ")\n"
      << "GL_VENDOR: " << info.gl_vendor << '\n'
      << "GL_RENDERER: " << info.gl_renderer << '\n'
      << "GL_VERSION: " << info.gl_version << '\n'
      << "GL_SHADING_LANGUAGE_VERSION: " << info.glsl_version << '\n'
      << "profile: " << (info.core_profile ? "core" : "not core")
      << (info.debug_context ? ", debug" : "") << '\n'
      << "compute shaders: " << (info.compute_shaders ? "yes" : "no");
  if (info.compute_shaders)
    out << " (max " << info.max_compute_invocations << " invocations per work group)";
  out << '\n';
  return out.str();
}

GlContext::GlContext(const GlContextOptions& options) {
  if (t_current != nullptr)
    throw std::logic_error(
        "GlContext: this thread already holds another GlContext; release() it before creating "
        "one here (thread rule: one context per thread at a time)");
  Created created = create(options);
  display_ = created.display;
  context_ = created.context;
  info_ = std::move(created.info);
  owner_.store(std::this_thread::get_id(), std::memory_order_release);
  t_current = this;
}

GlContext::~GlContext() {
  const auto display = static_cast<EGLDisplay>(display_);
  const auto context = static_cast<EGLContext>(context_);
  if (is_current()) {
    if (debug_sink_) glDebugMessageCallback(nullptr, nullptr);
    eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    t_current = nullptr;
  } else if (owner_.load(std::memory_order_acquire) != std::thread::id{}) {
    // EGL defers the destruction until that thread lets go; say so, never throw here.
    spdlog::error(
        "GlContext destroyed while current on another thread: destroy it on its owner or "
        "after release() (thread rule)");
  }
  eglDestroyContext(display, context);
  display_users().release(display);
}

void GlContext::make_current() {
  if (is_current()) return;
  if (t_current != nullptr)
    throw std::logic_error(
        "GlContext::make_current: this thread holds another GlContext; release() it first "
        "(thread rule: one context per thread at a time)");
  std::thread::id nobody{};
  if (!owner_.compare_exchange_strong(nobody, std::this_thread::get_id(),
                                      std::memory_order_acq_rel))
    throw std::logic_error(
        "GlContext::make_current: the context is current on another thread; that thread must "
        "release() it first (thread rule: one owner at a time)");
  const auto display = static_cast<EGLDisplay>(display_);
  // eglBindAPI is per thread, and epoxy asks the bound API which context is current.
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE ||
      eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, static_cast<EGLContext>(context_)) !=
          EGL_TRUE) {
    const std::string error = last_egl_error();
    owner_.store(std::thread::id{}, std::memory_order_release);
    throw std::runtime_error("GlContext::make_current: eglMakeCurrent failed with " + error);
  }
  t_current = this;
}

void GlContext::release() {
  require_current("release");
  eglBindAPI(EGL_OPENGL_API);
  if (eglMakeCurrent(static_cast<EGLDisplay>(display_), EGL_NO_SURFACE, EGL_NO_SURFACE,
                     EGL_NO_CONTEXT) != EGL_TRUE)
    throw std::runtime_error("GlContext::release: eglMakeCurrent(EGL_NO_CONTEXT) failed with " +
                             last_egl_error());
  t_current = nullptr;
  owner_.store(std::thread::id{}, std::memory_order_release);
}

void GlContext::throw_not_current(const char* what) const {
  const auto owner = owner_.load(std::memory_order_acquire);
  std::ostringstream msg;
  msg << "GlContext::" << what << " called on thread " << std::this_thread::get_id() << ", but ";
  if (owner == std::thread::id{})
    msg << "the context is current on no thread";
  else
    msg << "the context is current on thread " << owner;
  msg << " (thread rule: only the owning thread may use the context; hand it over with "
         "release() on the owner and make_current() on the new thread)";
  throw std::logic_error(msg.str());
}

void GlContext::finish() {
  require_current("finish");
  glFinish();
}

void APIENTRY GlContext::debug_trampoline(GLenum source, GLenum type, GLuint id, GLenum severity,
                                          GLsizei length, const GLchar* message, const void* user) {
  const auto* self = static_cast<const GlContext*>(user);
  const GlDebugMessage m{source, type, id, severity,
                         length >= 0 ? std::string_view(message, static_cast<std::size_t>(length))
                                     : std::string_view(message)};
  try {
    self->debug_sink_(m);
  } catch (...) {
    // The driver called us: an exception must not unwind through it.
    spdlog::error("GL debug sink threw; message was: {}", m.text);
  }
}

void GlContext::enable_debug_output(GlDebugSink sink, bool notifications) {
  require_current("enable_debug_output");
  // KHR_debug is core since 4.3, and the context is at least 4.5.
  debug_sink_ = sink ? std::move(sink) : GlDebugSink(log_gl_debug_message);
  glEnable(GL_DEBUG_OUTPUT);
  glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
  glDebugMessageCallback(&GlContext::debug_trampoline, this);
  glDebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DONT_CARE, 0, nullptr, GL_TRUE);
  if (!notifications)
    glDebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DEBUG_SEVERITY_NOTIFICATION, 0, nullptr,
                          GL_FALSE);
  gl_check("enable_debug_output");
}

void GlContext::disable_debug_output() {
  require_current("disable_debug_output");
  glDisable(GL_DEBUG_OUTPUT);
  glDebugMessageCallback(nullptr, nullptr);
  debug_sink_ = nullptr;
  gl_check("disable_debug_output");
}

}  // namespace vvs::render
