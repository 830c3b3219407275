#pragma once
// GlContext: the one owner of a headless OpenGL 4.5 core context, created through EGL
// without a window or pbuffer (EGL_KHR_surfaceless_context; render into framebuffer
// objects). GL entry points come from libepoxy.
//
// Platforms: the EGL device platform (EGL_EXT_platform_device, what NVIDIA's headless
// driver offers) is preferred; Mesa's surfaceless platform (EGL_MESA_platform_surfaceless,
// llvmpipe in CI) is the fallback. `EglPlatform::automatic` tries them in that order.
//
// Thread rule: the context is current on exactly one thread at a time, its owner. The
// constructor makes it current on the constructing thread; release() (on the owner) and
// make_current() (on the new thread) hand it over explicitly. Every method that touches
// GL checks the calling thread first and throws std::logic_error otherwise; GL code
// outside this class calls require_current() before touching GL. A thread holds at most
// one GlContext at a time.
//
// Set-up only: construction is slow (driver load) and throws std::runtime_error naming
// what is missing. Nothing here is real-time safe.

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include "host/render/gl_check.hpp"

namespace vvs::render {

enum class EglPlatform { automatic, device, surfaceless };

// "auto", "device", "surfaceless"; throws std::invalid_argument naming the allowed values.
EglPlatform parse_egl_platform(std::string_view name);
std::string_view to_string(EglPlatform platform);

struct GlContextOptions {
  EglPlatform platform = EglPlatform::automatic;
  // Device platform only: use this device (index into eglQueryDevicesEXT) instead of the
  // first one that works. With automatic it selects the device tried before the fallback.
  std::optional<int> device_index;
  // Create the context with the debug flag: drivers then report more through KHR_debug
  // (see GlContext::enable_debug_output). Slower; for diagnosis.
  bool debug_context = false;
};

// What the context reports, recorded once at construction (reading it touches no GL).
struct GlInfo {
  EglPlatform platform = EglPlatform::automatic;  // the one in use: device or surfaceless
  int device_index = -1;                          // device platform: the device in use
  int device_count = 0;                           // device platform: devices EGL enumerated
  std::string device_description;                 // e.g. "/dev/dri/card0", "software (Mesa)"
  int egl_major = 0;
  int egl_minor = 0;
  std::string egl_vendor;
  std::string egl_version;
  std::string gl_vendor;
  std::string gl_renderer;
  std::string gl_version;
  std::string glsl_version;
  int gl_major = 0;
  int gl_minor = 0;
  bool core_profile = false;
  bool debug_context = false;
  bool compute_shaders = false;              // GL 4.3+ or GL_ARB_compute_shader
  std::int32_t max_compute_invocations = 0;  // GL_MAX_COMPUTE_WORK_GROUP_INVOCATIONS
};

// Multi-line "key: value" report (what vvs-gl-info prints).
std::string describe(const GlInfo& info);

class GlContext {
 public:
  // Creates the context and makes it current on this thread. Throws std::runtime_error
  // naming the platform and what is missing; std::logic_error if this thread already
  // holds another GlContext.
  explicit GlContext(const GlContextOptions& options = {});
  // Releases the context if it is current on this thread, destroys it, and terminates
  // the EGL display when no other GlContext uses it. Destroy on the owning thread, or
  // after release(): a context current elsewhere cannot be released from here.
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;
  GlContext(GlContext&&) = delete;
  GlContext& operator=(GlContext&&) = delete;

  const GlInfo& info() const { return info_; }

  // Makes the context current on the calling thread. Throws std::logic_error if another
  // thread owns it (it must release() first) or this thread holds another GlContext.
  void make_current();
  // On the owning thread: detaches the context so that another thread can take it.
  void release();
  // True if the calling thread owns the context.
  bool is_current() const {
    return owner_.load(std::memory_order_acquire) == std::this_thread::get_id();
  }

  // The cheap thread check every GL-touching method runs; `what` names the caller in
  // the message. Throws std::logic_error naming the thread rule.
  void require_current(const char* what) const {
    if (!is_current()) [[unlikely]]
      throw_not_current(what);
  }

  // glFinish: waits until the GPU has done all submitted work.
  void finish();

  // Switches KHR_debug output on: GL messages go to `sink` (spdlog when empty), on the
  // calling thread (GL_DEBUG_OUTPUT_SYNCHRONOUS), so a message arrives inside the GL call
  // that caused it. Notifications are filtered out unless `notifications`.
  void enable_debug_output(GlDebugSink sink = {}, bool notifications = false);
  void disable_debug_output();

 private:
  [[noreturn]] void throw_not_current(const char* what) const;
  static void APIENTRY debug_trampoline(GLenum source, GLenum type, GLuint id, GLenum severity,
                                        GLsizei length, const GLchar* message, const void* user);

  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  GlInfo info_;
  std::atomic<std::thread::id> owner_{};
  GlDebugSink debug_sink_;
};

}  // namespace vvs::render
