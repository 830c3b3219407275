#pragma once
// A camera image on the GPU for the kernels that compare renders with it
// (SsdKernel, NormalEquationsKernel): the 8-bit grey frame as a texture, and
// its intensity gradients (grey levels per pixel) computed there by a compute
// shader, in a region only if asked (the part's window), so the cost follows
// the part.
//
// Gradient: the 3x3 Sobel pair scaled by 1/8, i.e. a central difference
// smoothed across it, with the border pixel repeated (BORDER_REPLICATE).
// gradient_reference() is the CPU definition (cv::Sobel) the tests compare with.
// Pixel (u, v) of the image is texel (u, v): top row first, as uploaded.
//
// Thread rule: the GlContext's owner only. upload() allocates nothing.

#include <epoxy/gl.h>
#include <opencv2/core.hpp>

#include "host/render/gl_context.hpp"
#include "host/render/projection.hpp"

namespace vvs::render {

class GpuImage {
 public:
  GpuImage(GlContext& context, int width, int height);
  ~GpuImage();
  GpuImage(const GpuImage&) = delete;
  GpuImage& operator=(const GpuImage&) = delete;

  // `grey`: CV_8UC1 of exactly width x height. Gradients are computed in
  // `gradient_region` (clipped to the image); an empty region means none.
  void upload(const cv::Mat& grey, const Window& gradient_region);
  void upload(const cv::Mat& grey) { upload(grey, {0, 0, width_, height_}); }

  // Reads the gradients of the last upload's region back (CV_32FC2: gx, gy),
  // region-sized; for tests and tools.
  void read_gradients(cv::Mat& gxy) const;

  int width() const { return width_; }
  int height() const { return height_; }
  const Window& gradient_region() const { return region_; }
  GLuint image_texture() const { return image_; }        // R8
  GLuint gradient_texture() const { return gradient_; }  // RG32F

 private:
  GlContext& ctx_;
  int width_, height_;
  Window region_{};
  GLuint program_ = 0, image_ = 0, gradient_ = 0;
};

// Throws std::invalid_argument naming `who` unless the render window lies in the image.
void check_window_inside(const Window& window, const GpuImage& image, const char* who);

// CPU reference: CV_32FC2 gradients of `grey` (CV_8UC1) in `region`.
void gradient_reference(const cv::Mat& grey, const Window& region, cv::Mat& gxy);

}  // namespace vvs::render
