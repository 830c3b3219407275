#include "host/synth/motion.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace vvs::synth {
namespace {

double minimum_jerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10 - 15 * s + 6 * s * s);
}

Eigen::Isometry3d moved(const Eigen::Isometry3d& base, const Eigen::Vector3d& dp,
                        const Eigen::Vector3d& rotation_vector) {
  Eigen::Isometry3d x = base;
  x.translation() += dp;
  if (rotation_vector.norm() > 0)
    x.linear() =
        Eigen::AngleAxisd(rotation_vector.norm(), rotation_vector.normalized()) * base.linear();
  return x;
}

}  // namespace

double motion_duration(std::string_view preset) {
  if (preset == "static") return 1.0;
  if (preset == "table2") return 14.0;
  if (preset == "table2-fast") return 3.5;
  if (preset == "leave-view") return 3.0;
  if (preset == "approach") return 2.0;
  throw std::invalid_argument("unknown motion '" + std::string(preset) +
                              "' (static, table2, table2-fast, leave-view, approach)");
}

Eigen::Isometry3d motion_pose(std::string_view preset, double t, const Eigen::Isometry3d& base) {
  const double d = motion_duration(preset);
  constexpr double deg = std::numbers::pi / 180;
  if (preset == "table2" || preset == "table2-fast") {
    const double s = minimum_jerk(t / d);
    return moved(base, s * Eigen::Vector3d(-0.125, -0.152, -0.066),
                 s * deg * Eigen::Vector3d(-44, 43, 54));
  }
  if (preset == "leave-view") {
    const double s = std::sin(std::numbers::pi * std::clamp(t / d, 0.0, 1.0));
    return moved(base, Eigen::Vector3d(0.35 * s * s, 0, 0), Eigen::Vector3d::Zero());
  }
  if (preset == "approach") {
    const double s = minimum_jerk(t / d);
    return moved(base, s * Eigen::Vector3d(0.015, 0, -0.02), Eigen::Vector3d::Zero());
  }
  return base;
}

}  // namespace vvs::synth
