#include "host/render/partial_sums.hpp"

#include <cstddef>
#include <stdexcept>
#include <string>

#include "host/render/gl_check.hpp"
#include "host/render/gl_program.hpp"

namespace vvs::render {
namespace {

// K components; lane l of component c sums runs l, l + lanes, ... in double,
// then a tree over the lanes in shared memory (256 doubles: 2 KiB).
const char* kSource = R"(
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Partials { float partial[]; };
layout(std430, binding = 1) writeonly buffer Sums { double sums[]; };
uniform uint u_runs;
const uint kLanes = 256u / K;
shared double s_sum[256];
void main() {
  uint layer = gl_WorkGroupID.x;
  uint i = gl_LocalInvocationIndex;
  uint c = i % K, lane = i / K;
  uint base = layer * u_runs * K;
  double v = 0.0;
  for (uint r = lane; r < u_runs; r += kLanes) v += double(partial[base + r * K + c]);
  s_sum[i] = v;
  barrier();
  for (uint s = kLanes / 2u; s > 0u; s >>= 1) {
    if (lane < s) s_sum[i] += s_sum[i + s * K];
    barrier();
  }
  if (lane == 0u) sums[layer * K + c] = s_sum[c];
}
)";

}  // namespace

PartialSums::PartialSums(GlContext& context, int components, int max_layers)
    : ctx_(context), components_(components), max_layers_(max_layers) {
  ctx_.require_current("PartialSums::PartialSums");
  if (components < 1 || components > 256 || (components & (components - 1)) != 0)
    throw std::invalid_argument("PartialSums: components must be a power of two in 1..256, got " +
                                std::to_string(components));
  if (max_layers < 1) throw std::invalid_argument("PartialSums: max_layers must be positive");
  const std::string source =
      "#version 450 core\nconst uint K = " + std::to_string(components) + "u;\n" + kSource;
  program_ = link_program({{GL_COMPUTE_SHADER, source.c_str()}}, "PartialSums");
  glCreateBuffers(1, &result_);
  glNamedBufferStorage(
      result_,
      static_cast<GLsizeiptr>(sizeof(double) * static_cast<std::size_t>(components * max_layers)),
      nullptr, 0);
  gl_check("PartialSums set-up");
}

PartialSums::~PartialSums() {
  if (!ctx_.is_current()) return;  // the context's owner tears GL down (thread rule)
  glDeleteProgram(program_);
  glDeleteBuffers(1, &result_);
}

void PartialSums::run(GLuint partials, int runs, int layers, double* sums) {
  ctx_.require_current("PartialSums::run");
  if (layers < 1 || layers > max_layers_ || runs < 1)
    throw std::invalid_argument("PartialSums::run: 1.." + std::to_string(max_layers_) +
                                " layers and at least one run");
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, partials);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, result_);
  glUseProgram(program_);
  glProgramUniform1ui(program_, glGetUniformLocation(program_, "u_runs"),
                      static_cast<GLuint>(runs));
  glDispatchCompute(static_cast<GLuint>(layers), 1, 1);
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  glGetNamedBufferSubData(
      result_, 0,
      static_cast<GLsizeiptr>(sizeof(double) * static_cast<std::size_t>(components_ * layers)),
      sums);
  gl_check("PartialSums::run");
}

}  // namespace vvs::render
