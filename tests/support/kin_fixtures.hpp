#pragma once
// The iiwa14 models and random configurations for the kinematics tests and benchmarks.

#include <algorithm>
#include <cmath>
#include <random>

#include "controller/kinematics/robot_model.hpp"

namespace vvs::test {

inline const kin::RobotModel& iiwa14() {
  static const kin::RobotModel m =
      kin::load_robot_yaml(VVS_SOURCE_DIR "/hw/models/robots/iiwa14.yaml");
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

// A smooth joint-space path within the limits whose joint speeds stay below 60 %
// of each joint's limit: its FK is a Cartesian path a tracker can follow at 1 ms.
struct SmoothPath {
  kin::Joints q0, amplitude, frequency;
  kin::Joints at(double t) const {
    kin::Joints q;
    for (int i = 0; i < kin::kJoints; ++i) q[i] = q0[i] + amplitude[i] * std::sin(frequency[i] * t);
    return q;
  }
};

inline SmoothPath random_path(const kin::RobotModel& m, std::mt19937_64& rng) {
  SmoothPath p;
  p.q0 = random_joints(m, rng, 0.5);
  for (int i = 0; i < kin::kJoints; ++i) {
    const double v = 0.6 * m.limits[static_cast<std::size_t>(i)].max_velocity_rad_s;
    p.frequency[i] = std::uniform_real_distribution<double>(0.5, 2.0)(rng);
    p.amplitude[i] = std::clamp(std::uniform_real_distribution<double>(-0.4, 0.4)(rng),
                                -v / p.frequency[i], v / p.frequency[i]);
  }
  return p;
}

}  // namespace vvs::test
