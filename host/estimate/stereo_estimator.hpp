#pragma once
// The interface every stereo pose estimator implements (the paper's WLS and
// hybrid methods, ours), so vvs-track, the benchmarks and the vision server
// drive them alike. Poses are camera_T_part in the LEFT camera frame (the
// paper's Σ_L), metres; the right camera's follow from the calibration.
//
// Thread rule: an estimator renders, so it lives on its GlContext's owning
// thread. Set-up (construction, start) allocates and throws; track() reuses
// its buffers and reports trouble in PartEstimate, not by throwing.

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "host/camera/stereo_calibration.hpp"
#include "host/parts/part_model.hpp"
#include "host/render/gl_context.hpp"

namespace vvs::estimate {

struct PartEstimate {
  Eigen::Isometry3d camera_T_part = Eigen::Isometry3d::Identity();
  bool tracked = false;  // false: lost (the pose is the last good one)
  int iterations = 0;    // optimiser iterations this frame
  int renders = 0;       // model renders this frame (both cameras)
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();  // (v, ω), left
  std::array<double, 2> noise_sigma{};  // residual scale per camera (grey levels)
  std::array<double, 2> weight{};       // per-camera weight used in the joint cost

  // The largest standard deviation along any direction, of position (m) and
  // of orientation (rad): what loss detection and the servo gate compare.
  double position_std() const { return largest_std(covariance.topLeftCorner<3, 3>()); }
  double rotation_std() const { return largest_std(covariance.bottomRightCorner<3, 3>()); }
  static double largest_std(const Eigen::Matrix3d& block) {
    return std::sqrt(std::max(
        0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(block).eigenvalues().maxCoeff()));
  }
};

class StereoEstimator {
 public:
  virtual ~StereoEstimator() = default;
  virtual std::string_view name() const = 0;
  // The initial pose of part `part` (index into the parts given at construction).
  virtual void start(int part, const Eigen::Isometry3d& camera_T_part) = 0;
  // A motion of part `part` known from outside since the last frame (the hand's,
  // from the robot's kinematics, for the part it holds), left-multiplied in Σ_L:
  // the next track() starts from motion · pose. Estimators without a motion
  // model ignore it (the default). Real-time rules as for track().
  virtual void predict_motion(int /*part*/, const Eigen::Isometry3d& /*motion*/) {}
  // One stereo frame (8-bit grey, the calibration's size): every started part.
  virtual void track(const cv::Mat& left, const cv::Mat& right, std::vector<PartEstimate>& out) = 0;
};

// Estimators are made from a typed configuration: estimator_config.hpp.

}  // namespace vvs::estimate
