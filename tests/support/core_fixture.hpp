#pragma once
// A ServoCore on loopback drives in virtual time, for the controller tests.

#include <vector>

#include "controller/kinematics/forward_kinematics.hpp"
#include "controller/servo_core.hpp"
#include "hw/drives/loopback_drives.hpp"

namespace vvs::test {

inline const kin::RobotModel& core_model() {
  static const kin::RobotModel m =
      kin::load_robot_yaml(VVS_SOURCE_DIR "/hw/models/robots/iiwa14.yaml");
  return m;
}

inline kin::Joints comfortable_joints() {
  kin::Joints q;
  q << 0.1, 0.5, -0.1, -1.3, 0.2, 0.9, 0.1;
  return q;
}

struct CoreRig {
  controller::CoreConfig config;
  drives::LoopbackDrives drives;
  controller::ServoCore core;
  std::int64_t now_ns = 0;
  std::uint64_t sequence = 0;
  drives::DriveFeedback feedback;

  explicit CoreRig(const controller::CoreConfig& c = {},
                   const kin::Joints& start = comfortable_joints())
      : config(c), drives(start, c.otg.period_s, 0.002), core(core_model(), c) {
    drives.activate();
  }

  // One tick, with an optional command arriving just before it.
  const controller::CoreState& tick(const controller::Command* c = nullptr) {
    (void)drives.read(feedback);
    const auto& q = core.tick(now_ns, feedback, c);
    (void)drives.write(q);
    now_ns += static_cast<std::int64_t>(config.otg.period_s * 1e9);
    return core.state();
  }
  controller::Command make(controller::Mode mode,
                           const Eigen::Vector3d& dp = Eigen::Vector3d::Zero(),
                           const Eigen::Vector3d& dr = Eigen::Vector3d::Zero(), double T = 0.01) {
    controller::Command c;
    c.sequence = ++sequence;
    c.capture_time_ns = now_ns;
    c.mode = mode;
    c.delta_position_m = dp;
    c.delta_rotation_rad = dr;
    c.image_cycle_s = T;
    return c;
  }
  const controller::CoreState& send(controller::Mode mode,
                                    const Eigen::Vector3d& dp = Eigen::Vector3d::Zero(),
                                    const Eigen::Vector3d& dr = Eigen::Vector3d::Zero(),
                                    double T = 0.01) {
    const auto c = make(mode, dp, dr, T);
    return tick(&c);
  }
};

}  // namespace vvs::test
