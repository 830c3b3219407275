#pragma once
// Masked sum of squared differences between a camera image and every layer of
// the last PartRenderer batch, on the GPU (GL compute shaders), without reading
// the renders back: the paper's GPU SSD (docs/paper.md, "The GPU SSD").
//   stage 1: one invocation per run of 32 pixels along a row and layer sums
//            them (no shared memory, no barrier) into a partial sum and count;
//   stage 2: PartialSums adds them per layer in double: N numbers out.
// Intensity of a render = 0.299 R + 0.587 G + 0.114 B (0..255); the camera
// image is the whole 8-bit frame in a GpuImage, the render a window of it; a
// pixel counts where the mask is not 0 (or equals `part_id` + 1 when given).
// Thread rule: the GlContext's owner only. run() allocates nothing.
// ssd_reference() is the CPU definition the tests compare against.

#include <array>
#include <vector>

#include <epoxy/gl.h>
#include <opencv2/core.hpp>

#include "host/render/gpu_image.hpp"
#include "host/render/part_renderer.hpp"
#include "host/render/partial_sums.hpp"

namespace vvs::render {

struct SsdResult {
  std::array<double, PartRenderer::kMaxBatch> ssd{};
  std::array<std::uint32_t, PartRenderer::kMaxBatch> pixels{};
  int layers = 0;
};

class SsdKernel {
 public:
  SsdKernel(GlContext& context, int max_width, int max_height);
  ~SsdKernel();
  SsdKernel(const SsdKernel&) = delete;
  SsdKernel& operator=(const SsdKernel&) = delete;

  // Every layer of the renderer's last render against `camera` (the frame the
  // render's window lies in). part_id < 0: every rendered pixel; else that part's.
  void run(const PartRenderer& renderer, const GpuImage& camera, int part_id, SsdResult& out);

 private:
  GlContext& ctx_;
  int max_w_, max_h_;
  GLuint stage1_ = 0, partials_ = 0;
  PartialSums sums_;
};

// CPU reference on read-back images: `rgb` CV_8UC3, `mask` CV_8UC1, `camera`
// CV_8UC1, all of the render's window (cut the camera frame to it).
void ssd_reference(const cv::Mat& rgb, const cv::Mat& mask, const cv::Mat& camera, int part_id,
                   double& ssd, std::uint32_t& pixels);

}  // namespace vvs::render
