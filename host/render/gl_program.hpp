#pragma once
// Compiles and links a GL program from its shader stages; throws
// std::runtime_error with `who`, the stage and the driver's log. Set-up only,
// on the context's owning thread.

#include <initializer_list>
#include <utility>

#include <epoxy/gl.h>

namespace vvs::render {

GLuint link_program(std::initializer_list<std::pair<GLenum, const char*>> stages, const char* who);

}  // namespace vvs::render
