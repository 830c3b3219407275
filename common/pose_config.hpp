#pragma once
// A pose in a configuration file, the one way every config writes one:
//   {position_mm: [x, y, z], rpy_deg: [roll, pitch, yaw]}   R = Rz(yaw) Ry(pitch) Rx(roll)
// Set-up only: throws ConfigError naming the file and key.

#include <numbers>

#include <Eigen/Geometry>

#include "common/config_reader.hpp"
#include "common/units.hpp"

namespace vvs {

inline Eigen::Isometry3d read_pose_mm_deg(ConfigSection s, double max_mm) {
  const auto p = s.numbers<3>("position_mm", -max_mm, max_mm);
  const auto r = s.numbers<3>("rpy_deg", -360.0, 360.0);
  Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
  x.translation() = Eigen::Vector3d(p[0], p[1], p[2]) * 1e-3;
  x.linear() = (Eigen::AngleAxisd(r[2] * vvs::kRadPerDeg, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(r[1] * vvs::kRadPerDeg, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(r[0] * vvs::kRadPerDeg, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return x;
}

}  // namespace vvs
