#pragma once
// The Gauss-Newton normal equations of the photometric pose cost, reduced on
// the GPU from a rendered template (intensity, metric depth, mask: one layer of
// the PartRenderer's last render) and a camera image with its gradients
// (GpuImage), without reading images back: 6x6 JᵀJ, Jᵀr and the cost out.
//
// Model (one camera, its frame): a template pixel u with depth Z is the
// surface point P = Z K⁻¹ (u, 1). The pose update is ξ = (v, ω) applied on
// the left in the camera frame, camera_T_part ← exp(ξ) · delta · camera_T_part
// (render), with `delta` the update accumulated since the render, so the
// template is reused over iterations without re-rendering:
//   P' = delta · P,   u' = π(P'),   r = I(u') − T(u)   (grey levels 0..255)
//   J = ∇I(u') · ∂π/∂P(P') · [ I₃ | −[P']ₓ ]          (analytic, at ξ = 0)
// I and ∇I are sampled bilinearly at u' (explicit texel fetches, so a GPU's
// low-precision filtering weights do not enter). A pixel counts when its mask
// is the part's (or any part when part_id < 0), Z' > 0 and u' lies where
// gradients were computed. Robust weight: Huber, w = min(1, k / |r|) (k ≤ 0:
// plain least squares). Two stages: runs of 32 pixels in float, then
// PartialSums in double.
// normal_equations_reference() is the CPU definition the tests compare with.
// Thread rule: the GlContext's owner only. run() allocates nothing.

#include <cstdint>

#include <Eigen/Geometry>
#include <epoxy/gl.h>
#include <opencv2/core.hpp>

#include "host/render/gpu_image.hpp"
#include "host/render/part_renderer.hpp"
#include "host/render/partial_sums.hpp"

namespace vvs::render {

struct NormalEquationsOptions {
  int part_id = -1;  // the part's pixels only; < 0: every rendered pixel
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();  // camera frame, since the render
  double huber_k = 0;  // grey levels; <= 0: no robust weighting
};

struct NormalEquations {
  Eigen::Matrix<double, 6, 6> jtj = Eigen::Matrix<double, 6, 6>::Zero();  // Σ w JᵀJ
  Eigen::Matrix<double, 6, 1> jtr = Eigen::Matrix<double, 6, 1>::Zero();  // Σ w Jᵀr
  double weighted_cost = 0;                                               // Σ w r²
  double cost = 0;                                                        // Σ r²
  std::uint32_t pixels = 0;
};

class NormalEquationsKernel {
 public:
  NormalEquationsKernel(GlContext& context, int max_width, int max_height);
  ~NormalEquationsKernel();
  NormalEquationsKernel(const NormalEquationsKernel&) = delete;
  NormalEquationsKernel& operator=(const NormalEquationsKernel&) = delete;

  // `layer` of the renderer's last render against `camera`, whose gradient
  // region must contain the render window.
  void run(const PartRenderer& renderer, int layer, const GpuImage& camera,
           const NormalEquationsOptions& options, NormalEquations& out);

 private:
  GlContext& ctx_;
  int max_w_, max_h_;
  GLuint stage1_ = 0, partials_ = 0;
  PartialSums sums_;
};

// CPU reference. `rgb` CV_8UC3, `depth` CV_32FC1, `mask` CV_8UC1: the render
// window's images; `camera` CV_8UC1: the whole frame; `gxy` CV_32FC2: the
// gradients of `gradient_region` (gradient_reference()).
void normal_equations_reference(const camera::Intrinsics& intrinsics, const Window& window,
                                const cv::Mat& rgb, const cv::Mat& depth, const cv::Mat& mask,
                                const cv::Mat& camera, const cv::Mat& gxy,
                                const Window& gradient_region,
                                const NormalEquationsOptions& options, NormalEquations& out);

}  // namespace vvs::render
