#pragma once
// Our estimator: Levenberg-Marquardt on the joint stereo photometric cost,
// with analytic Jacobians from rendered depth, robust and per-camera weights,
// coarse to fine, and tracking-loss detection with re-initialisation.
//
// Per part, camera and pyramid level a *template* is rendered (area-averaged
// over supersamples, the background filled from the camera image, smoothed as
// the images are): the visible surface points with a strong intensity
// gradient (at most max_points, one per small grid cell), each stored in the
// part's frame with its template intensity T. It is reused across iterations and frames and
// re-rendered only when the pose has moved more than refresh_* from where it was rendered. For a
// pose X (left camera) a point P is at Q_L = X P, Q_j = E_j Q_L in camera j (E_L = I, E_R =
// right_T_left), and its residual is
//   r = I_j(π_j(Q_j)) − (a_j T + b_j)
// with a gain a_j and bias b_j per camera (illumination). The update is
// ξ = (v, ω) on the left in the left camera frame, X ← exp(ξ) X, so
//   ∂r/∂ξ = ∇I_j · ∂π_j/∂Q · R_Ej · [ I₃ | −[Q_L]ₓ ],  ∂r/∂a_j = −T,  ∂r/∂b_j = −1.
// Both cameras enter one cost with weights 1/σ_j², σ_j the robust (MAD) scale
// of camera j's residuals, and Tukey weights per point (occlusion, highlights);
// one rigid pose seen through the calibrated extrinsics is the stereo constraint.
// The pose covariance is the inverse of the weighted JᵀJ (pose block).
// The template's intensities are the render's shading times a gain per flat
// region and camera learned from the images (see learn_appearance), so lights
// that are not at the camera do not bias the pose.
// Loss: too few points in the images, too few inliers, a template/image
// correlation too low, or a too uncertain position or orientation. While lost, each frame searches
// a grid of positions, then of orientations at the best positions, around the last good pose
// (and where the part last stood still) on the coarsest level and refines the best.
// The templates' shading starts as a model (the headlight) and becomes the
// scene's light as the images show it (estimate_light).
//
// Thread rule: the GlContext's owner only. track() reuses its scratch buffers
// across frames; it is host code, not real-time code (no allocation test).

#include <array>
#include <memory>
#include <vector>

#include "host/estimate/stereo_estimator.hpp"
#include "host/render/part_renderer.hpp"
#include "host/render/shading.hpp"

namespace vvs::estimate {

struct PhotometricOptions {
  int levels = 3;           // pyramid levels (0 = full resolution)
  int max_iterations = 10;  // per level
  int max_points = 1000;    // per camera and level
  int cell_px = 1;          // one point per cell of this size (per level)
  // Templates are rendered with s x s samples per pixel and area-averaged, as a
  // camera pixel integrates; only pixels wholly on the part become points.
  int template_supersample = 2;
  // Both the images and the templates are smoothed by this Gaussian (px) before
  // sampling: bilinear interpolation of a sharp texture is far from what the
  // camera would see at a sub-pixel shift, which biases the minimum towards
  // pixel-aligned poses. Template pixels off the part take the camera image.
  double smoothing_sigma = 1.0;
  double min_gradient = 4.0;             // grey levels per pixel, in the template
  double refresh_translation_m = 0.001;  // re-render the template past this...
  double refresh_rotation_rad = 0.02;    // ...or this (about 1.1°)
  // After a coarse-to-fine frame (start, re-init, fast motion), or where the
  // part moved less than a quarter of refresh_* since the last frame (coming to
  // rest), the full-resolution template is rendered again at the result and
  // refined once more while the result is this far from where the template was
  // rendered (its background fill and shading then agree), at most
  // `final_rerenders` times. Other frames skip this (the template is near, and
  // each render pair costs more than all iterations on llvmpipe). A template
  // rendered this far from the pose biases the estimate towards it: at
  // 0.002 rad (2.3 times Table I's 0.05 deg) the plug settled with 0.036 deg
  // of roll on average from one start pose, 0.012 deg at 0.001 rad. Tighter
  // (0.0005 rad) re-renders at every noisy frame, and a template that follows
  // the estimate drifts with it where the part is half hidden.
  double final_translation_m = 0.0001;
  double final_rotation_rad = 0.001;
  int final_rerenders = 2;
  double tukey_c = 4.685;   // in units of σ
  double min_sigma = 0.5;   // grey levels (noise-free images)
  bool photometric = true;  // estimate gain and bias per camera
  // Constant-velocity prediction. Off by default: the optimiser converges
  // slowly along weakly observed directions (a flat part's tilt), and
  // extrapolating its partial corrections is unstable (seen diverging on a
  // static sequence after 35 frames). Motion up to the table2-fast speed is
  // tracked without it.
  bool predict = false;
  // Loss detection and re-initialisation.
  double min_valid_fraction = 0.4;
  double min_inlier_fraction = 0.5;
  // Template/image correlation (ZNCC, per camera) a fit needs to count as
  // tracked, and below which a frame starts coarse to fine.
  double min_correlation = 0.7;
  double coarse_below_correlation = 0.9;
  double max_position_std_m = 0.003;
  // A direction the image no longer fixes (the CD's spin with its label
  // hidden) shows as a large orientation standard deviation: not tracked.
  double max_rotation_std_rad = 0.002;
  double search_radius_m = 0.06;
  double search_step_m = 0.01;
  // Re-acquisition also tries these rotations (about each axis of the left
  // camera, through the part's origin, both signs) at the best positions: a
  // part that comes back into view has turned as well as moved.
  double search_rotation_rad = 0.26;  // about 15°
  int search_rotation_steps = 2;      // 0: positions only
  // Appearance learned from the images: the renderer's shading is only a
  // model, so each flat region of a part (its triangles grouped by normal,
  // within region_angle_rad) gets a gain per camera, the median ratio of image
  // to render over the pixels well inside it, measured where the template is
  // rendered; the template is drawn with those gains. Learned at the start pose
  // and whenever a part is tracked with the template near the result, blended
  // at appearance_rate. Off: the render's shading is taken as it is.
  bool learn_appearance = true;
  double region_angle_rad = 0.17;  // about 10°
  double appearance_rate = 0.3;
  // Stop rule: an accepted step smaller than this many standard deviations
  // of the pose (the step's Mahalanobis length under the fit's own
  // information) ends the level: further steps cannot change the estimate.
  double stop_step_std = 0.02;
  // The templates' light model (render/shading.hpp), its light direction in
  // the left camera's frame: the headlight by default. With estimate_light
  // (and learn_appearance), one directional light for the scene is estimated
  // from how bright each flat region of the tracked parts is against its
  // normal, and becomes the model where it differs from it by more than
  // light_change_rad or 0.02 of ambient: as a part turns, its faces then
  // brighten and darken as the images do, and the learned gains per region
  // stay what they were. light_rate: the share of each tracked frame in the
  // evidence.
  render::Shading shading;
  bool estimate_light = true;
  double light_rate = 0.1;
  double light_change_rad = 0.017;  // about 1°
  double light_min_spread = 0.06;   // rad, about 3.4°
};

class PhotometricTracker final : public StereoEstimator {
 public:
  PhotometricTracker(render::GlContext& context, const camera::StereoCalibration& rig,
                     const std::vector<parts::Mesh>& parts, const PhotometricOptions& options = {});
  ~PhotometricTracker() override;
  std::string_view name() const override { return "ours"; }
  void start(int part, const Eigen::Isometry3d& camera_T_part) override;
  void predict_motion(int part, const Eigen::Isometry3d& motion) override;
  void track(const cv::Mat& left, const cv::Mat& right, std::vector<PartEstimate>& out) override;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace vvs::estimate
