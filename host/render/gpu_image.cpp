#include "host/render/gpu_image.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "host/render/gl_check.hpp"
#include "host/render/gl_program.hpp"

namespace vvs::render {
namespace {

const char* kSobel = R"(#version 450 core
layout(local_size_x = 16, local_size_y = 8) in;
layout(binding = 0) uniform sampler2D u_image;
layout(rg32f, binding = 0) uniform writeonly image2D u_gradient;
uniform ivec4 u_region;  // x0, y0, width, height
uniform ivec2 u_size;
float at(int x, int y) {
  return texelFetch(u_image, clamp(ivec2(x, y), ivec2(0), u_size - 1), 0).r * 255.0;
}
void main() {
  ivec2 q = ivec2(gl_GlobalInvocationID.xy);
  if (q.x >= u_region.z || q.y >= u_region.w) return;
  int x = u_region.x + q.x, y = u_region.y + q.y;
  float a = at(x - 1, y - 1), b = at(x, y - 1), c = at(x + 1, y - 1);
  float d = at(x - 1, y), f = at(x + 1, y);
  float g = at(x - 1, y + 1), h = at(x, y + 1), i = at(x + 1, y + 1);
  float gx = ((c + 2.0 * f + i) - (a + 2.0 * d + g)) * 0.125;
  float gy = ((g + 2.0 * h + i) - (a + 2.0 * b + c)) * 0.125;
  imageStore(u_gradient, ivec2(x, y), vec4(gx, gy, 0.0, 0.0));
}
)";

Window clip(const Window& w, int width, int height) {
  const int x0 = std::clamp(w.x0, 0, width), y0 = std::clamp(w.y0, 0, height);
  const int x1 = std::clamp(w.x0 + std::max(w.width, 0), 0, width);
  const int y1 = std::clamp(w.y0 + std::max(w.height, 0), 0, height);
  return {x0, y0, x1 - x0, y1 - y0};
}

}  // namespace

GpuImage::GpuImage(GlContext& context, int width, int height)
    : ctx_(context), width_(width), height_(height) {
  ctx_.require_current("GpuImage::GpuImage");
  if (width < 1 || height < 1) throw std::invalid_argument("GpuImage: empty image size");
  if (!ctx_.info().compute_shaders) throw std::runtime_error("GpuImage: no compute shaders");
  program_ = link_program({{GL_COMPUTE_SHADER, kSobel}}, "GpuImage gradients");
  glCreateTextures(GL_TEXTURE_2D, 1, &image_);
  glTextureStorage2D(image_, 1, GL_R8, width, height);
  glCreateTextures(GL_TEXTURE_2D, 1, &gradient_);
  glTextureStorage2D(gradient_, 1, GL_RG32F, width, height);
  for (GLuint t : {image_, gradient_}) {
    glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(t, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  }
  gl_check("GpuImage set-up");
}

GpuImage::~GpuImage() {
  if (!ctx_.is_current()) return;  // the context's owner tears GL down (thread rule)
  glDeleteProgram(program_);
  glDeleteTextures(1, &image_);
  glDeleteTextures(1, &gradient_);
}

void GpuImage::upload(const cv::Mat& grey, const Window& gradient_region) {
  ctx_.require_current("GpuImage::upload");
  if (grey.type() != CV_8UC1 || grey.cols != width_ || grey.rows != height_)
    throw std::invalid_argument("GpuImage::upload: expected 8-bit grey " + std::to_string(width_) +
                                "x" + std::to_string(height_) + ", got " +
                                std::to_string(grey.cols) + "x" + std::to_string(grey.rows) +
                                " of type " + std::to_string(grey.type()));
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, static_cast<GLint>(grey.step[0]));
  glTextureSubImage2D(image_, 0, 0, 0, width_, height_, GL_RED, GL_UNSIGNED_BYTE, grey.data);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  region_ = clip(gradient_region, width_, height_);
  if (region_.width > 0 && region_.height > 0) {
    glUseProgram(program_);
    glProgramUniform4i(program_, glGetUniformLocation(program_, "u_region"), region_.x0, region_.y0,
                       region_.width, region_.height);
    glProgramUniform2i(program_, glGetUniformLocation(program_, "u_size"), width_, height_);
    glBindTextureUnit(0, image_);
    glBindImageTexture(0, gradient_, 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RG32F);
    glDispatchCompute(static_cast<GLuint>((region_.width + 15) / 16),
                      static_cast<GLuint>((region_.height + 7) / 8), 1);
    // The kernels read the gradients with texelFetch.
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT);
  }
  gl_check("GpuImage::upload");
}

void GpuImage::read_gradients(cv::Mat& gxy) const {
  ctx_.require_current("GpuImage::read_gradients");
  gxy.create(region_.height, region_.width, CV_32FC2);
  if (gxy.empty()) return;
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glGetTextureSubImage(gradient_, 0, region_.x0, region_.y0, 0, region_.width, region_.height, 1,
                       GL_RG, GL_FLOAT, static_cast<GLsizei>(gxy.total() * gxy.elemSize()),
                       gxy.data);
  gl_check("GpuImage::read_gradients");
}

void check_window_inside(const Window& w, const GpuImage& image, const char* who) {
  if (w.x0 < 0 || w.y0 < 0 || w.width < 1 || w.height < 1 || w.x0 + w.width > image.width() ||
      w.y0 + w.height > image.height())
    throw std::invalid_argument(std::string(who) + ": the render window (" + std::to_string(w.x0) +
                                ", " + std::to_string(w.y0) + ", " + std::to_string(w.width) + "x" +
                                std::to_string(w.height) + ") does not lie in the " +
                                std::to_string(image.width()) + "x" +
                                std::to_string(image.height()) + " camera image");
}

void gradient_reference(const cv::Mat& grey, const Window& region, cv::Mat& gxy) {
  cv::Mat gx, gy;
  cv::Sobel(grey, gx, CV_32F, 1, 0, 3, 0.125, 0, cv::BORDER_REPLICATE);
  cv::Sobel(grey, gy, CV_32F, 0, 1, 3, 0.125, 0, cv::BORDER_REPLICATE);
  const Window r = clip(region, grey.cols, grey.rows);
  const cv::Rect roi(r.x0, r.y0, r.width, r.height);
  cv::merge(std::vector<cv::Mat>{gx(roi), gy(roi)}, gxy);
}

}  // namespace vvs::render
