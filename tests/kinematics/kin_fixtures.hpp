#pragma once
// The iiwa14 models and random configurations for the kinematics tests and benchmarks.

#include <random>

#include "controller/kinematics/robot_model.hpp"

namespace vvs::test {

inline const kin::RobotModel& iiwa14() {
  static const kin::RobotModel m = kin::load_robot_yaml(VVS_SOURCE_DIR "/hw/robots/iiwa14.yaml");
  return m;
}

// Uniform inside the limits, shrunk by `margin` rad at each end.
inline kin::Joints random_joints(const kin::RobotModel& m, std::mt19937_64& rng,
                                 double margin = 0) {
  kin::Joints q;
  for (int i = 0; i < kin::kJoints; ++i) {
    const auto& l = m.limits[static_cast<std::size_t>(i)];
    q[i] = std::uniform_real_distribution<double>(l.min_rad + margin, l.max_rad - margin)(rng);
  }
  return q;
}

}  // namespace vvs::test
