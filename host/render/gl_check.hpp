#pragma once
// GL error checks that name the call, and the KHR_debug message type used by
// GlContext::enable_debug_output. Needs a current context (see gl_context.hpp's thread
// rule); not for the hot path of a frame loop unless the frame can afford glGetError's
// round trip (it synchronises on some drivers).

#include <functional>
#include <string>
#include <string_view>

#include <epoxy/gl.h>

namespace vvs::render {

// "GL_INVALID_ENUM", ... or "GL error 0x…" for codes outside the core set.
std::string gl_error_name(GLenum error);

// Drains glGetError; throws std::runtime_error "<call> failed: GL_INVALID_VALUE" (every
// pending error named) if any was set.
void gl_check(std::string_view call);

struct GlDebugMessage {
  GLenum source = 0;
  GLenum type = 0;
  GLuint id = 0;
  GLenum severity = 0;
  std::string_view text;  // valid only during the callback
};

using GlDebugSink = std::function<void(const GlDebugMessage&)>;

// "GL_DEBUG_TYPE_ERROR" style names for logs.
std::string_view gl_debug_source_name(GLenum source);
std::string_view gl_debug_type_name(GLenum type);
std::string_view gl_debug_severity_name(GLenum severity);

// The default sink: spdlog, level from the severity (high: error, medium: warn, low: info,
// notification: debug).
void log_gl_debug_message(const GlDebugMessage& message);

}  // namespace vvs::render
