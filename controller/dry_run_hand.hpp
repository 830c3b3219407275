#pragma once
// --dry-run stand-in for the arm: each accepted servo command moves a virtual
// hand by its displacement at once (Δp in the base frame, Δo pre-multiplied as a
// base-frame rotation). Real-time safe. The OTG and a drive loopback replace the
// "at once" in the controller-core issue.

#include <Eigen/Geometry>

#include "proto/eigen_convert.hpp"

namespace vvs::controller {

class DryRunHand {
 public:
  explicit DryRunHand(const Eigen::Isometry3d& start = Eigen::Isometry3d::Identity())
      : base_T_hand_(start) {}

  void apply(const vvs::v1::ServoCommand& c) noexcept {
    if (c.mode() != vvs::v1::COMMAND_MODE_SERVO) return;
    base_T_hand_.translation() += proto::to_eigen(c.delta_position_m());
    base_T_hand_.linear() = proto::rotation_from_vector(proto::to_eigen(c.delta_rotation_rad())) *
                            base_T_hand_.linear();
  }

  const Eigen::Isometry3d& base_T_hand() const { return base_T_hand_; }

 private:
  Eigen::Isometry3d base_T_hand_;
};

}  // namespace vvs::controller
