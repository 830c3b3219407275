#pragma once
// Whether a frame's estimates may move the robot, and how far: the quality
// gate in front of the PBVS law. A frame whose estimate of either part is lost
// or too uncertain sends HOLD, never motion; a displacement above the step
// limit is shortened (never refused: the controller would fault on it). Pure
// and allocation-free.

#include <Eigen/Core>

#include "host/estimate/stereo_estimator.hpp"

namespace vvs::server {

enum class HoldReason {
  none,
  lost_m,       // the estimator lost ObjectM
  lost_f,       // ... ObjectF
  uncertain_m,  // tracked, but the covariance is above the gate
  uncertain_f,
  not_finite,      // the law produced NaN/inf (never sent)
  camera_lost,     // no stereo pair within the camera timeout
  starting,        // before the first estimate
  hand_disagrees,  // ObjectM's estimate does not move as the hand holding it does
  cycle_too_long,  // T above the controller's limit: it would refuse the SERVO
};
const char* to_string(HoldReason reason);

struct GateLimits {
  double max_position_std_m = 0.001;
  double max_rotation_std_rad = 0.01;
};

// none when both parts are tracked within the limits. Estimators that report
// no covariance (all zeros) are gated on tracking alone.
HoldReason gate(const estimate::PartEstimate& m, const estimate::PartEstimate& f,
                const GateLimits& limits);

// The controller's limits on a SERVO command's T (its control.min_image_cycle_ms
// and max_image_cycle_ms): it refuses one outside them. A HOLD's T is not checked.
struct CycleLimits {
  double min_s = 0.001;
  double max_s = 0.200;
};

// Makes `cycle_s` (T) one the controller takes: below the minimum it is raised to
// it (the displacement then spans a longer cycle: the hand moves slower, never
// faster); above the maximum (or not finite) the frame holds, cycle_too_long, and T
// stays as measured. none otherwise. Frames whose T is back within the limit servo.
HoldReason cycle_gate(double& cycle_s, const CycleLimits& limits);

// Scales dp and dw by one factor so that |dp| <= max_m and |dw| <= max_rad,
// keeping the twist's direction (the hand still heads straight for the goal).
// Returns the factor (1: unchanged).
double limit_step(Eigen::Vector3d& dp, Eigen::Vector3d& dw, double max_m, double max_rad);

// ObjectM sits in the hand, so its estimated motion in Σ_L must be the hand's
// motion as the controller reports it (turned into Σ_L by camera_to_base and
// the grasp). An estimate that stays put while the hand moves (an optimiser
// stuck on a part it no longer sees) or drifts off would otherwise be servoed
// on until a joint limit. Motions are compared from the first frame on, which
// cancels a constant camera_to_base or grasp error; the tolerance has to cover
// the telemetry lagging the image (about one image cycle of hand motion).
class HandAgreement {
 public:
  // The disagreement (m) of this frame's positions of ObjectM in Σ_L, estimated
  // and from the reported hand; the first call sets the reference (0).
  double update(const Eigen::Vector3d& estimated, const Eigen::Vector3d& from_hand) {
    if (!started_) {
      started_ = true;
      offset_ = estimated - from_hand;
    }
    return (estimated - from_hand - offset_).norm();
  }

 private:
  bool started_ = false;
  Eigen::Vector3d offset_ = Eigen::Vector3d::Zero();
};

// The PBVS error e (position m, orientation rad) is below both tolerances.
bool settled(const Eigen::Matrix<double, 6, 1>& error, double tol_m, double tol_rad);

}  // namespace vvs::server
