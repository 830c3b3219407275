#include "host/render/gl_program.hpp"

#include <stdexcept>
#include <string>
#include <vector>

namespace vvs::render {
namespace {
const char* stage_name(GLenum kind) {
  switch (kind) {
    case GL_VERTEX_SHADER:
      return "vertex";
    case GL_GEOMETRY_SHADER:
      return "geometry";
    case GL_FRAGMENT_SHADER:
      return "fragment";
    case GL_COMPUTE_SHADER:
      return "compute";
    default:
      return "other";
  }
}
}  // namespace

GLuint link_program(std::initializer_list<std::pair<GLenum, const char*>> stages, const char* who) {
  std::vector<GLuint> shaders;
  const auto cleanup = [&shaders] {
    for (GLuint s : shaders) glDeleteShader(s);
  };
  char log[2048] = "";
  for (const auto& [kind, source] : stages) {
    const GLuint s = glCreateShader(kind);
    shaders.push_back(s);
    glShaderSource(s, 1, &source, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      glGetShaderInfoLog(s, sizeof log, nullptr, log);
      cleanup();
      throw std::runtime_error(std::string(who) + ": " + stage_name(kind) +
                               " shader does not compile: " + log);
    }
  }
  const GLuint p = glCreateProgram();
  for (GLuint s : shaders) glAttachShader(p, s);
  glLinkProgram(p);
  cleanup();  // the program keeps what it needs
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    glDeleteProgram(p);
    throw std::runtime_error(std::string(who) + ": program does not link: " + log);
  }
  return p;
}

}  // namespace vvs::render
