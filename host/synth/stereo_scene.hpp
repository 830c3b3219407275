#pragma once
// The synthetic stereo camera pair: parts at given poses in the left camera
// frame Σ_L, in front of a textured background plane 0.9 m away, optionally an
// occluding bar, rendered for both cameras of a calibrated rig; every pixel is
// the area average of supersample² renders (a sensor integrates over its
// pixel), lit as SceneLook says, with an optional blur, a gain and bias (illumination) and Gaussian
// noise per camera, deterministic for (seed, frame). The sequence generator
// and the cell simulator both draw their images here.
//
// Thread rule: the GlContext's owner only (it renders). Set-up throws.

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "host/camera/stereo_calibration.hpp"
#include "host/parts/part_model.hpp"
#include "host/render/part_renderer.hpp"

namespace vvs::synth {

struct SceneLook {
  int supersample = 3;                     // 1..8
  double noise_left = 2, noise_right = 2;  // σ, grey levels
  double blur_sigma = 0;                   // px; 0 = none
  bool background = true;
  bool occluder = false;  // a dark bar that render() may place
  // The lighting (render::Shading, its light direction in the LEFT camera's
  // frame: one light for both cameras), and whether the parts are drawn in one
  // uniform colour each (their texture's mean) instead of their texture.
  render::Shading shading;
  bool untextured = false;
  std::uint64_t seed = 1;
};

class StereoScene {
 public:
  StereoScene(render::GlContext& context, const camera::StereoCalibration& rig,
              const SceneLook& look);
  // Parts are drawn in the order added; returns the part's index.
  int add_part(const parts::Mesh& mesh);
  // One stereo pair: left_T_part[i] for part i, the occluder where given (needs
  // look.occluder), intensity gain and bias, and the frame number (noise seed).
  void render(const std::vector<Eigen::Isometry3d>& left_T_part,
              const std::optional<Eigen::Isometry3d>& left_T_occluder, double gain, double bias,
              std::uint64_t frame, cv::Mat& left, cv::Mat& right);
  const camera::StereoCalibration& rig() const { return rig_; }

 private:
  camera::StereoCalibration rig_;
  SceneLook look_;
  render::PartRenderer left_, right_;
  std::vector<int> ids_;
  int background_ = -1, occluder_ = -1;
  std::vector<render::SceneItem> items_;
  cv::Mat fine_, grey_, noisy_, noise_;
};

// Poses for scripting scenes: translation in metres, rotation about an axis in degrees.
Eigen::Isometry3d make_pose(double x, double y, double z, const Eigen::Matrix3d& r);
Eigen::Matrix3d rotation_deg(double angle_deg, const Eigen::Vector3d& axis);

}  // namespace vvs::synth
