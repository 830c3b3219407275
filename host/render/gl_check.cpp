#include "host/render/gl_check.hpp"

#include <cstdio>
#include <stdexcept>

#include <spdlog/spdlog.h>

namespace vvs::render {

std::string gl_error_name(GLenum error) {
  switch (error) {
    case GL_NO_ERROR:
      return "GL_NO_ERROR";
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
    case GL_STACK_UNDERFLOW:
      return "GL_STACK_UNDERFLOW";
    case GL_STACK_OVERFLOW:
      return "GL_STACK_OVERFLOW";
    case GL_CONTEXT_LOST:
      return "GL_CONTEXT_LOST";
    default:
      break;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "GL error 0x%04X", error);
  return buf;
}

void gl_check(std::string_view call) {
  std::string errors;
  // Bounded: after a lost context some drivers keep returning an error.
  for (int i = 0; i < 16; ++i) {
    const GLenum e = glGetError();
    if (e == GL_NO_ERROR) break;
    if (!errors.empty()) errors += ", ";
    errors += gl_error_name(e);
    if (e == GL_CONTEXT_LOST) break;
  }
  if (!errors.empty()) throw std::runtime_error(std::string(call) + " failed: " + errors);
}

std::string_view gl_debug_source_name(GLenum source) {
  switch (source) {
    case GL_DEBUG_SOURCE_API:
      return "GL_DEBUG_SOURCE_API";
    case GL_DEBUG_SOURCE_WINDOW_SYSTEM:
      return "GL_DEBUG_SOURCE_WINDOW_SYSTEM";
    case GL_DEBUG_SOURCE_SHADER_COMPILER:
      return "GL_DEBUG_SOURCE_SHADER_COMPILER";
    case GL_DEBUG_SOURCE_THIRD_PARTY:
      return "GL_DEBUG_SOURCE_THIRD_PARTY";
    case GL_DEBUG_SOURCE_APPLICATION:
      return "GL_DEBUG_SOURCE_APPLICATION";
    case GL_DEBUG_SOURCE_OTHER:
      return "GL_DEBUG_SOURCE_OTHER";
    default:
      return "GL_DEBUG_SOURCE_?";
  }
}

std::string_view gl_debug_type_name(GLenum type) {
  switch (type) {
    case GL_DEBUG_TYPE_ERROR:
      return "GL_DEBUG_TYPE_ERROR";
    case GL_DEBUG_TYPE_DEPRECATED_BEHAVIOR:
      return "GL_DEBUG_TYPE_DEPRECATED_BEHAVIOR";
    case GL_DEBUG_TYPE_UNDEFINED_BEHAVIOR:
      return "GL_DEBUG_TYPE_UNDEFINED_BEHAVIOR";
    case GL_DEBUG_TYPE_PORTABILITY:
      return "GL_DEBUG_TYPE_PORTABILITY";
    case GL_DEBUG_TYPE_PERFORMANCE:
      return "GL_DEBUG_TYPE_PERFORMANCE";
    case GL_DEBUG_TYPE_MARKER:
      return "GL_DEBUG_TYPE_MARKER";
    case GL_DEBUG_TYPE_PUSH_GROUP:
      return "GL_DEBUG_TYPE_PUSH_GROUP";
    case GL_DEBUG_TYPE_POP_GROUP:
      return "GL_DEBUG_TYPE_POP_GROUP";
    case GL_DEBUG_TYPE_OTHER:
      return "GL_DEBUG_TYPE_OTHER";
    default:
      return "GL_DEBUG_TYPE_?";
  }
}

std::string_view gl_debug_severity_name(GLenum severity) {
  switch (severity) {
    case GL_DEBUG_SEVERITY_HIGH:
      return "GL_DEBUG_SEVERITY_HIGH";
    case GL_DEBUG_SEVERITY_MEDIUM:
      return "GL_DEBUG_SEVERITY_MEDIUM";
    case GL_DEBUG_SEVERITY_LOW:
      return "GL_DEBUG_SEVERITY_LOW";
    case GL_DEBUG_SEVERITY_NOTIFICATION:
      return "GL_DEBUG_SEVERITY_NOTIFICATION";
    default:
      return "GL_DEBUG_SEVERITY_?";
  }
}

void log_gl_debug_message(const GlDebugMessage& m) {
  spdlog::level::level_enum level = spdlog::level::debug;
  switch (m.severity) {
    case GL_DEBUG_SEVERITY_HIGH:
      level = spdlog::level::err;
      break;
    case GL_DEBUG_SEVERITY_MEDIUM:
      level = spdlog::level::warn;
      break;
    case GL_DEBUG_SEVERITY_LOW:
      level = spdlog::level::info;
      break;
    default:
      break;
  }
  spdlog::log(level, "GL {} {} id {}: {}", gl_debug_source_name(m.source),
              gl_debug_type_name(m.type), m.id, m.text);
}

}  // namespace vvs::render
