#pragma once
// What `vision-server run` and `teach` both set up from the configuration, in
// one validated step (M3T-style SetUp): the stereo calibration, the two parts,
// the GL context and the estimator (on the calling thread, which becomes the
// estimation thread), the undistortion maps and the camera source. Throws
// naming the file or key at fault; nothing is half set up.

#include <memory>
#include <optional>
#include <vector>

#include "host/camera/stereo_calibration.hpp"
#include "host/camera/undistort.hpp"
#include "host/capture/camera_source.hpp"
#include "host/capture/sequence.hpp"
#include "host/estimate/stereo_estimator.hpp"
#include "host/parts/part_model.hpp"
#include "host/render/gl_context.hpp"
#include "host/server/host_config.hpp"

namespace vvs::server {

class ControllerLink;

struct VisionSetup {
  camera::StereoCalibration rig;
  std::vector<parts::Part> parts;  // [0] ObjectM, [1] ObjectF
  std::unique_ptr<render::GlContext> gl;
  std::unique_ptr<estimate::StereoEstimator> estimator;
  std::unique_ptr<camera::Undistorter> undistort[2];
  std::unique_ptr<capture::CameraSource> source;    // null when the caller brings images
  std::optional<capture::SequenceReader> sequence;  // ground truth, for a sequence source
};

// `open_source` false: no camera source (teach from image files).
VisionSetup set_up(const host::VisionConfig& config, bool open_source);

// The camera source the configuration names, for images of `width` x `height`.
std::unique_ptr<capture::CameraSource> open_camera_source(const host::CameraConfig& config,
                                                          int width, int height);

// Where part `index` (0 = M, 1 = F) starts: its configured pose (in Σ_L, or in
// the base frame through the camera-to-base calibration), the sequence's
// ground truth at the first frame, or (ObjectM) the hand's pose as the
// controller reports it (`base_T_hand`), through the grasp and the
// camera-to-base calibration: left_T_m = base_T_left⁻¹ · base_T_hand · hand_T_m.
Eigen::Isometry3d initial_pose(const host::VisionConfig& config, const VisionSetup& setup,
                               int index, const std::optional<Eigen::Isometry3d>& base_T_hand);

// The hand's pose in the controller's newest telemetry, if there is any.
std::optional<Eigen::Isometry3d> reported_hand(const ControllerLink& link);

// Undistorts a pair into `left`/`right` (the estimator's input).
void undistort(const VisionSetup& setup, const capture::StereoFrame& in, cv::Mat& left,
               cv::Mat& right);

}  // namespace vvs::server
