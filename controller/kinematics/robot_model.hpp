#pragma once
// The arm's kinematic description: a 7-joint SRS chain in standard DH form
// (A_i = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)), joint limits, flange and tool.
// Constant after set-up (Pinocchio's "Model"); the kernels take it by reference.
// Loading and validation throw; nothing here is on the real-time path.

#include <array>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

namespace vvs::kin {

inline constexpr int kJoints = 7;
using Joints = Eigen::Matrix<double, kJoints, 1>;

struct JointLimits {
  double min_rad = 0.0;
  double max_rad = 0.0;
  double max_velocity_rad_s = 0.0;
};

struct RobotModel {
  std::string name;
  // Standard DH of the chain; the analytic IK needs the SRS pattern (check_srs).
  std::array<double, kJoints> d_m{};
  std::array<double, kJoints> a_m{};
  std::array<double, kJoints> alpha_rad{};
  // Direction of each joint relative to its DH axis: θ_i = direction_i · q_i.
  // A URDF whose joint turns the other way than the DH frame gets -1.
  std::array<int, kJoints> direction{1, 1, 1, 1, 1, 1, 1};
  std::array<JointLimits, kJoints> limits{};
  Eigen::Isometry3d dh7_T_flange = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d flange_T_tool = Eigen::Isometry3d::Identity();

  Eigen::Isometry3d dh7_T_tool() const { return dh7_T_flange * flange_T_tool; }
  bool within_limits(const Joints& q, double tolerance = 0.0) const noexcept;
};

// URDF's roll-pitch-yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll), angles in rad.
Eigen::Matrix3d rotation_from_rpy(double roll, double pitch, double yaw) noexcept;
// The inverse, with pitch in [-π/2, π/2] and roll, yaw in (-π, π].
Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& r) noexcept;

class RobotModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws RobotModelError saying what breaks the spherical-shoulder / revolute
// elbow / spherical-wrist structure the analytic IK relies on: a_i = 0,
// d_2 = d_4 = d_6 = 0, α = (-90, 90, 90, -90, -90, 90, 0) deg, positive
// upper-arm and forearm lengths, limits inside (-180, 180] deg, positive speeds.
void check_srs(const RobotModel& model);

// hw/models/robots/*.yaml (strict; see hw/models/robots/iiwa14.yaml) or a URDF (by extension).
// Throws vvs::ConfigError or RobotModelError naming the file and the problem.
RobotModel load_robot(const std::filesystem::path& file);
RobotModel load_robot_yaml(const std::filesystem::path& file);

}  // namespace vvs::kin
