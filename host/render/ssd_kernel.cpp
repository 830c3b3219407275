#include "host/render/ssd_kernel.hpp"

#include <stdexcept>
#include <string>

#include "host/render/gl_check.hpp"
#include "host/render/gl_program.hpp"

namespace vvs::render {
namespace {

constexpr int kRun = 32;  // pixels per stage-1 invocation (as in the shader)

// One invocation per run of kRun pixels along a row: no shared memory and no
// barrier (llvmpipe, CI's renderer, runs work groups as coroutines that switch
// at every barrier; a GPU does not mind either way).
const char* kStage1 = R"(#version 450 core
layout(local_size_x = 64) in;
layout(binding = 0) uniform sampler2DArray u_color;
layout(binding = 1) uniform usampler2DArray u_mask;
layout(binding = 2) uniform sampler2D u_image;
layout(std430, binding = 0) writeonly buffer Partials { vec2 partial[]; };  // (ssd, pixels)
uniform ivec2 u_size;
uniform ivec2 u_offset;  // the window's origin in the camera frame
uniform int u_part;  // mask value to count; 0: any part
uniform int u_runs_per_row;
uniform int u_runs;  // runs per layer
const int kRun = 32;
void main() {
  int i = int(gl_GlobalInvocationID.x);
  int layer = int(gl_WorkGroupID.y);
  if (i >= u_runs) return;
  int y = i / u_runs_per_row;
  int x0 = (i % u_runs_per_row) * kRun;
  int x1 = min(x0 + kRun, u_size.x);
  vec2 v = vec2(0.0);
  for (int x = x0; x < x1; ++x) {
    ivec3 p = ivec3(x, y, layer);
    uint id = texelFetch(u_mask, p, 0).r;
    if (id != 0u && (u_part == 0 || id == uint(u_part))) {
      vec3 c = texelFetch(u_color, p, 0).rgb * 255.0;
      float d = dot(c, vec3(0.299, 0.587, 0.114)) - texelFetch(u_image, ivec2(x, y) + u_offset, 0).r * 255.0;
      v += vec2(d * d, 1.0);
    }
  }
  partial[layer * u_runs + i] = v;
}
)";

int runs(int w, int h) {
  return (w + kRun - 1) / kRun * h;
}

}  // namespace

SsdKernel::SsdKernel(GlContext& context, int max_width, int max_height)
    : ctx_(context),
      max_w_(max_width),
      max_h_(max_height),
      sums_(context, 2, PartRenderer::kMaxBatch) {
  ctx_.require_current("SsdKernel::SsdKernel");
  if (!ctx_.info().compute_shaders) throw std::runtime_error("SsdKernel: no compute shaders");
  stage1_ = link_program({{GL_COMPUTE_SHADER, kStage1}}, "SsdKernel stage 1");
  glCreateBuffers(1, &partials_);
  glNamedBufferStorage(partials_,
                       static_cast<GLsizeiptr>(sizeof(float) * 2 * PartRenderer::kMaxBatch *
                                               static_cast<std::size_t>(runs(max_w_, max_h_))),
                       nullptr, 0);
  gl_check("SsdKernel set-up");
}

SsdKernel::~SsdKernel() {
  if (!ctx_.is_current()) return;
  glDeleteProgram(stage1_);
  glDeleteBuffers(1, &partials_);
}

void SsdKernel::run(const PartRenderer& r, const GpuImage& camera, int part_id, SsdResult& out) {
  ctx_.require_current("SsdKernel::run");
  const Window& win = r.last_window();
  check_window_inside(win, camera, "SsdKernel::run");
  if (win.width > max_w_ || win.height > max_h_)
    throw std::invalid_argument("SsdKernel::run: window larger than the kernel's " +
                                std::to_string(max_w_) + "x" + std::to_string(max_h_));
  const int layers = r.last_layers();
  const int n = runs(win.width, win.height);
  glBindTextureUnit(0, r.color_texture());
  glBindTextureUnit(1, r.mask_texture());
  glBindTextureUnit(2, camera.image_texture());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, partials_);
  glUseProgram(stage1_);
  glProgramUniform2i(stage1_, glGetUniformLocation(stage1_, "u_size"), win.width, win.height);
  glProgramUniform2i(stage1_, glGetUniformLocation(stage1_, "u_offset"), win.x0, win.y0);
  glProgramUniform1i(stage1_, glGetUniformLocation(stage1_, "u_part"),
                     part_id < 0 ? 0 : part_id + 1);
  glProgramUniform1i(stage1_, glGetUniformLocation(stage1_, "u_runs_per_row"),
                     (win.width + kRun - 1) / kRun);
  glProgramUniform1i(stage1_, glGetUniformLocation(stage1_, "u_runs"), n);
  // The render's writes must be visible to the texture fetches.
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_FRAMEBUFFER_BARRIER_BIT);
  glDispatchCompute(static_cast<GLuint>((n + 63) / 64), static_cast<GLuint>(layers), 1);
  double raw[2 * PartRenderer::kMaxBatch];
  sums_.run(partials_, n, layers, raw);
  gl_check("SsdKernel::run");
  out.layers = layers;
  for (int k = 0; k < layers; ++k) {
    out.ssd[static_cast<std::size_t>(k)] = raw[2 * k];
    out.pixels[static_cast<std::size_t>(k)] = static_cast<std::uint32_t>(raw[2 * k + 1]);
  }
}

void ssd_reference(const cv::Mat& rgb, const cv::Mat& mask, const cv::Mat& camera, int part_id,
                   double& ssd, std::uint32_t& pixels) {
  ssd = 0;
  pixels = 0;
  for (int y = 0; y < rgb.rows; ++y) {
    for (int x = 0; x < rgb.cols; ++x) {
      const auto id = mask.at<std::uint8_t>(y, x);
      if (id == 0 || (part_id >= 0 && id != part_id + 1)) continue;
      const auto& c = rgb.at<cv::Vec3b>(y, x);
      const double d = 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2] - camera.at<std::uint8_t>(y, x);
      ssd += d * d;
      ++pixels;
    }
  }
}

}  // namespace vvs::render
