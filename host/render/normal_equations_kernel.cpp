#include "host/render/normal_equations_kernel.hpp"

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

#include "host/render/gl_check.hpp"
#include "host/render/gl_program.hpp"

namespace vvs::render {
namespace {

constexpr int kRun = 32;         // pixels per stage-1 invocation (as in the shader)
constexpr int kComponents = 32;  // 21 JᵀJ (upper, row-major), 6 Jᵀr, Σwr², Σr², n, 2 unused

const char* kStage1 = R"(#version 450 core
layout(local_size_x = 64) in;
layout(binding = 0) uniform sampler2DArray u_color;
layout(binding = 1) uniform sampler2DArray u_depth;
layout(binding = 2) uniform usampler2DArray u_mask;
layout(binding = 3) uniform sampler2D u_image;
layout(binding = 4) uniform sampler2D u_gradient;
layout(std430, binding = 0) writeonly buffer Partials { float partial[]; };
uniform ivec4 u_window;  // x0, y0, width, height in the camera image
uniform ivec4 u_region;  // where the gradients are
uniform int u_layer;
uniform int u_part;  // mask value to use; 0: any part
uniform int u_runs_per_row;
uniform int u_runs;
uniform vec4 u_k;  // fx, fy, cx, cy
uniform mat4 u_delta;
uniform float u_huber;
const int kRun = 32;
void main() {
  int i = int(gl_GlobalInvocationID.x);
  if (i >= u_runs) return;
  int y = i / u_runs_per_row;
  int x0 = (i % u_runs_per_row) * kRun;
  int x1 = min(x0 + kRun, u_window.z);
  float acc[32];
  for (int k = 0; k < 32; ++k) acc[k] = 0.0;
  vec2 lo = vec2(u_region.xy), hi = vec2(u_region.xy + u_region.zw - 1);
  for (int x = x0; x < x1; ++x) {
    ivec3 p = ivec3(x, y, u_layer);
    uint id = texelFetch(u_mask, p, 0).r;
    if (id == 0u || (u_part != 0 && id != uint(u_part))) continue;
    float z = texelFetch(u_depth, p, 0).r;
    if (z <= 0.0) continue;
    vec2 u = vec2(x + u_window.x, y + u_window.y);
    vec3 P = vec3((u - u_k.zw) * z / u_k.xy, z);
    vec3 Q = (u_delta * vec4(P, 1.0)).xyz;
    if (Q.z <= 0.0) continue;
    vec2 q = u_k.xy * Q.xy / Q.z + u_k.zw;
    if (any(lessThan(q, lo)) || any(greaterThan(q, hi))) continue;
    ivec2 a0 = ivec2(floor(q));
    vec2 f = q - vec2(a0);
    ivec2 a1 = min(a0 + 1, ivec2(hi));
    float i00 = texelFetch(u_image, a0, 0).r, i10 = texelFetch(u_image, ivec2(a1.x, a0.y), 0).r;
    float i01 = texelFetch(u_image, ivec2(a0.x, a1.y), 0).r, i11 = texelFetch(u_image, a1, 0).r;
    vec2 g00 = texelFetch(u_gradient, a0, 0).rg, g10 = texelFetch(u_gradient, ivec2(a1.x, a0.y), 0).rg;
    vec2 g01 = texelFetch(u_gradient, ivec2(a0.x, a1.y), 0).rg, g11 = texelFetch(u_gradient, a1, 0).rg;
    float I = 255.0 * mix(mix(i00, i10, f.x), mix(i01, i11, f.x), f.y);
    vec2 g = mix(mix(g00, g10, f.x), mix(g01, g11, f.x), f.y);
    float T = dot(texelFetch(u_color, p, 0).rgb * 255.0, vec3(0.299, 0.587, 0.114));
    float r = I - T;
    float w = (u_huber > 0.0 && abs(r) > u_huber) ? u_huber / abs(r) : 1.0;
    float iz = 1.0 / Q.z;
    vec2 gf = g * u_k.xy * iz;
    vec3 jv = vec3(gf, -dot(gf, Q.xy) * iz);
    vec3 jw = cross(Q, jv);
    float j[6] = float[6](jv.x, jv.y, jv.z, jw.x, jw.y, jw.z);
    int k = 0;
    for (int m = 0; m < 6; ++m) {
      float wm = w * j[m];
      for (int n = m; n < 6; ++n) acc[k++] += wm * j[n];
      acc[21 + m] += wm * r;
    }
    acc[27] += w * r * r;
    acc[28] += r * r;
    acc[29] += 1.0;
  }
  for (int k = 0; k < 32; ++k) partial[i * 32 + k] = acc[k];
}
)";

int runs(int w, int h) {
  return (w + kRun - 1) / kRun * h;
}

bool contains(const Window& outer, const Window& inner) {
  return inner.x0 >= outer.x0 && inner.y0 >= outer.y0 &&
         inner.x0 + inner.width <= outer.x0 + outer.width &&
         inner.y0 + inner.height <= outer.y0 + outer.height;
}

// Unpacks the 32 sums (both implementations produce them in this layout).
void unpack(const double* s, NormalEquations& out) {
  int k = 0;
  for (int m = 0; m < 6; ++m) {
    for (int n = m; n < 6; ++n) {
      out.jtj(m, n) = out.jtj(n, m) = s[k++];
    }
    out.jtr(m) = s[21 + m];
  }
  out.weighted_cost = s[27];
  out.cost = s[28];
  out.pixels = static_cast<std::uint32_t>(std::llround(s[29]));
}

}  // namespace

NormalEquationsKernel::NormalEquationsKernel(GlContext& context, int max_width, int max_height)
    : ctx_(context), max_w_(max_width), max_h_(max_height), sums_(context, kComponents, 1) {
  ctx_.require_current("NormalEquationsKernel::NormalEquationsKernel");
  stage1_ = link_program({{GL_COMPUTE_SHADER, kStage1}}, "NormalEquationsKernel stage 1");
  glCreateBuffers(1, &partials_);
  glNamedBufferStorage(partials_,
                       static_cast<GLsizeiptr>(sizeof(float) * kComponents *
                                               static_cast<std::size_t>(runs(max_w_, max_h_))),
                       nullptr, 0);
  gl_check("NormalEquationsKernel set-up");
}

NormalEquationsKernel::~NormalEquationsKernel() {
  if (!ctx_.is_current()) return;  // the context's owner tears GL down (thread rule)
  glDeleteProgram(stage1_);
  glDeleteBuffers(1, &partials_);
}

void NormalEquationsKernel::run(const PartRenderer& r, int layer, const GpuImage& camera,
                                const NormalEquationsOptions& o, NormalEquations& out) {
  ctx_.require_current("NormalEquationsKernel::run");
  const Window& win = r.last_window();
  check_window_inside(win, camera, "NormalEquationsKernel::run");
  if (win.width > max_w_ || win.height > max_h_)
    throw std::invalid_argument("NormalEquationsKernel::run: window larger than the kernel's " +
                                std::to_string(max_w_) + "x" + std::to_string(max_h_));
  if (!contains(camera.gradient_region(), win))
    throw std::invalid_argument(
        "NormalEquationsKernel::run: the camera image's gradients do not cover the render window");
  if (layer < 0 || layer >= r.last_layers())
    throw std::invalid_argument("NormalEquationsKernel::run: layer " + std::to_string(layer) +
                                " was not rendered");
  const camera::Intrinsics& k = r.camera();
  const Window& g = camera.gradient_region();
  const int n = runs(win.width, win.height);
  const Eigen::Matrix4f delta = o.delta.matrix().cast<float>();
  glBindTextureUnit(0, r.color_texture());
  glBindTextureUnit(1, r.depth_texture());
  glBindTextureUnit(2, r.mask_texture());
  glBindTextureUnit(3, camera.image_texture());
  glBindTextureUnit(4, camera.gradient_texture());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, partials_);
  glUseProgram(stage1_);
  const auto loc = [this](const char* name) { return glGetUniformLocation(stage1_, name); };
  glProgramUniform4i(stage1_, loc("u_window"), win.x0, win.y0, win.width, win.height);
  glProgramUniform4i(stage1_, loc("u_region"), g.x0, g.y0, g.width, g.height);
  glProgramUniform1i(stage1_, loc("u_layer"), layer);
  glProgramUniform1i(stage1_, loc("u_part"), o.part_id < 0 ? 0 : o.part_id + 1);
  glProgramUniform1i(stage1_, loc("u_runs_per_row"), (win.width + kRun - 1) / kRun);
  glProgramUniform1i(stage1_, loc("u_runs"), n);
  glProgramUniform4f(stage1_, loc("u_k"), static_cast<float>(k.fx), static_cast<float>(k.fy),
                     static_cast<float>(k.cx), static_cast<float>(k.cy));
  glProgramUniformMatrix4fv(stage1_, loc("u_delta"), 1, GL_FALSE, delta.data());
  glProgramUniform1f(stage1_, loc("u_huber"), static_cast<float>(o.huber_k));
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_FRAMEBUFFER_BARRIER_BIT);
  glDispatchCompute(static_cast<GLuint>((n + 63) / 64), 1, 1);
  double s[kComponents];
  sums_.run(partials_, n, 1, s);
  gl_check("NormalEquationsKernel::run");
  unpack(s, out);
}

void normal_equations_reference(const camera::Intrinsics& k, const Window& win, const cv::Mat& rgb,
                                const cv::Mat& depth, const cv::Mat& mask, const cv::Mat& camera,
                                const cv::Mat& gxy, const Window& g,
                                const NormalEquationsOptions& o, NormalEquations& out) {
  double s[kComponents] = {};
  const Eigen::Matrix3d R = o.delta.linear();
  const Eigen::Vector3d t = o.delta.translation();
  const double lo_x = g.x0, lo_y = g.y0, hi_x = g.x0 + g.width - 1, hi_y = g.y0 + g.height - 1;
  const auto grad = [&](int x, int y) { return gxy.at<cv::Vec2f>(y - g.y0, x - g.x0); };
  for (int y = 0; y < win.height; ++y) {
    for (int x = 0; x < win.width; ++x) {
      const auto id = mask.at<std::uint8_t>(y, x);
      if (id == 0 || (o.part_id >= 0 && id != o.part_id + 1)) continue;
      const double z = depth.at<float>(y, x);
      if (z <= 0) continue;
      const double u = x + win.x0, v = y + win.y0;
      const Eigen::Vector3d P((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z);
      const Eigen::Vector3d Q = R * P + t;
      if (Q.z() <= 0) continue;
      const double qx = k.fx * Q.x() / Q.z() + k.cx, qy = k.fy * Q.y() / Q.z() + k.cy;
      if (qx < lo_x || qy < lo_y || qx > hi_x || qy > hi_y) continue;
      const int ax = static_cast<int>(std::floor(qx)), ay = static_cast<int>(std::floor(qy));
      const double fx = qx - ax, fy = qy - ay;
      const int bx = std::min(ax + 1, static_cast<int>(hi_x)),
                by = std::min(ay + 1, static_cast<int>(hi_y));
      const auto lerp2 = [&](double a, double b, double c, double d) {
        return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
      };
      const auto I = [&](int px, int py) { return double(camera.at<std::uint8_t>(py, px)); };
      const double i = lerp2(I(ax, ay), I(bx, ay), I(ax, by), I(bx, by));
      const cv::Vec2f g00 = grad(ax, ay), g10 = grad(bx, ay), g01 = grad(ax, by),
                      g11 = grad(bx, by);
      const double gx = lerp2(g00[0], g10[0], g01[0], g11[0]);
      const double gy = lerp2(g00[1], g10[1], g01[1], g11[1]);
      const auto& c = rgb.at<cv::Vec3b>(y, x);
      const double r = i - (0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]);
      const double w = o.huber_k > 0 && std::abs(r) > o.huber_k ? o.huber_k / std::abs(r) : 1.0;
      const double iz = 1 / Q.z();
      const Eigen::Vector3d jv(gx * k.fx * iz, gy * k.fy * iz,
                               -(gx * k.fx * Q.x() + gy * k.fy * Q.y()) * iz * iz);
      const Eigen::Vector3d jw = Q.cross(jv);
      const double j[6] = {jv.x(), jv.y(), jv.z(), jw.x(), jw.y(), jw.z()};
      int n = 0;
      for (int a = 0; a < 6; ++a) {
        for (int b = a; b < 6; ++b) s[n++] += w * j[a] * j[b];
        s[21 + a] += w * j[a] * r;
      }
      s[27] += w * r * r;
      s[28] += r * r;
      s[29] += 1;
    }
  }
  unpack(s, out);
}

}  // namespace vvs::render
