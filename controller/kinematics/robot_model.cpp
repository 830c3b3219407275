#include "controller/kinematics/robot_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "common/config_reader.hpp"
#include "common/units.hpp"
#include "controller/kinematics/urdf_robot.hpp"

namespace vvs::kin {
namespace {

constexpr std::array<double, kJoints> kSrsAlphaDeg = {-90, 90, 90, -90, -90, 90, 0};

Eigen::Isometry3d read_frame(ConfigSection s) {
  const auto xyz = s.numbers<3>("xyz_mm", -10'000, 10'000);
  const auto rpy = s.numbers<3>("rpy_deg", -360, 360);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = rotation_from_rpy(rpy[0] * vvs::kRadPerDeg, rpy[1] * vvs::kRadPerDeg,
                                 rpy[2] * vvs::kRadPerDeg);
  t.translation() = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]) * 1e-3;
  return t;
}

}  // namespace

Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw) noexcept {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& r) noexcept {
  return {std::atan2(r(2, 1), r(2, 2)), std::asin(std::clamp(-r(2, 0), -1.0, 1.0)),
          std::atan2(r(1, 0), r(0, 0))};
}

bool RobotModel::within_limits(const Joints& q, double tolerance) const noexcept {
  for (int i = 0; i < kJoints; ++i) {
    const auto& l = limits[static_cast<std::size_t>(i)];
    if (!(q[i] >= l.min_rad - tolerance && q[i] <= l.max_rad + tolerance)) return false;
  }
  return true;
}

void check_srs(const RobotModel& m) {
  std::ostringstream why;
  for (std::size_t i = 0; i < kJoints; ++i) {
    const auto j = std::to_string(i + 1);
    if (std::abs(m.a_m[i]) > 1e-9)
      why << "joint " << j << ": a must be 0 (offset links are not SRS); ";
    if ((i == 1 || i == 3 || i == 5) && std::abs(m.d_m[i]) > 1e-9) {
      why << "joint " << j << ": d must be 0 (the axes must intersect); ";
    }
    if (std::abs(m.alpha_rad[i] - kSrsAlphaDeg[i] * vvs::kRadPerDeg) > 1e-9) {
      why << "joint " << j << ": alpha must be " << kSrsAlphaDeg[i] << " deg, is "
          << m.alpha_rad[i] / vvs::kRadPerDeg << "; ";
    }
    const auto& l = m.limits[i];
    if (!(l.min_rad < l.max_rad) || l.min_rad <= -std::numbers::pi - 1e-12 ||
        l.max_rad > std::numbers::pi + 1e-12) {
      why << "joint " << j << ": limits must satisfy -180 < min < max <= 180 deg; ";
    }
    if (!(l.max_velocity_rad_s > 0)) why << "joint " << j << ": max velocity must be positive; ";
    if (m.direction[i] != 1 && m.direction[i] != -1)
      why << "joint " << j << ": direction must be 1 or -1; ";
  }
  if (!(m.d_m[2] > 0) || !(m.d_m[4] > 0))
    why << "upper arm (d3) and forearm (d5) must be positive; ";
  if (m.d_m[6] < 0) why << "d7 must not be negative; ";
  const std::string text = why.str();
  if (!text.empty()) {
    throw RobotModelError(
        "robot '" + m.name +
        "' is not a 7-DOF SRS arm the analytic IK can solve: " + text.substr(0, text.size() - 2));
  }
}

RobotModel load_robot_yaml(const std::filesystem::path& file) {
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  RobotModel m;
  m.name = root.text("name");
  const auto joints = root.sections("joints", kJoints, kJoints);
  for (std::size_t i = 0; i < kJoints; ++i) {
    auto j = joints[i];
    m.d_m[i] = j.number("d_mm", -10'000, 10'000) * 1e-3;
    m.a_m[i] = j.number("a_mm", -10'000, 10'000, 0.0) * 1e-3;
    m.alpha_rad[i] = j.number("alpha_deg", -180, 180) * vvs::kRadPerDeg;
    m.direction[i] = static_cast<int>(j.integer("direction", -1, 1, 1));
    if (m.direction[i] == 0) j.fail("direction", "expected 1 or -1, got 0");
    auto& l = m.limits[i];
    l.min_rad = j.number("min_deg", -180, 180) * vvs::kRadPerDeg;
    l.max_rad = j.number("max_deg", -180, 180) * vvs::kRadPerDeg;
    if (l.min_rad >= l.max_rad) j.fail("min_deg", "must be below max_deg");
    l.max_velocity_rad_s = j.number("max_velocity_deg_s", 0.1, 10'000) * vvs::kRadPerDeg;
  }
  if (auto f = root.optional_section("flange")) m.dh7_T_flange = read_frame(*f);
  if (auto t = root.optional_section("tool")) m.flange_T_tool = read_frame(*t);
  doc.finish();
  try {
    check_srs(m);
  } catch (const RobotModelError& e) {
    throw RobotModelError(file.string() + ": " + e.what());
  }
  return m;
}

RobotModel load_robot(const std::filesystem::path& file) {
  const auto ext = file.extension().string();
  if (ext == ".urdf" || ext == ".xml") return load_robot_urdf(file);
  if (ext == ".yaml" || ext == ".yml") return load_robot_yaml(file);
  throw RobotModelError(file.string() + ": unknown robot description type '" + ext +
                        "' (expected .yaml or .urdf)");
}

}  // namespace vvs::kin
