#pragma once
// Loading a 7-DOF arm from URDF (urdfdom): the chain from the root link to the
// tip is read, checked to be an SRS arm in its zero pose, and converted to the
// DH RobotModel the analytic IK uses. UrdfChain evaluates the URDF's own
// kinematics, so tests can prove both descriptions agree. Set-up only.

#include <array>
#include <filesystem>
#include <string>

#include <Eigen/Geometry>

#include "controller/kinematics/robot_model.hpp"

namespace vvs::kin {

// The revolute joints and fixed transforms of a URDF chain, as the URDF says.
class UrdfChain {
 public:
  // `tip`: the link to stop at; empty = follow the only path to a leaf.
  // Throws RobotModelError for a missing file, a branching tree without a tip,
  // prismatic/floating joints, or a chain without exactly 7 moving joints.
  static UrdfChain load(const std::filesystem::path& file, const std::string& tip = "");

  Eigen::Isometry3d fk(const Joints& q) const;  // base_T_tip
  const std::string& robot_name() const { return name_; }
  const std::string& tip_link() const { return tip_; }
  const std::array<JointLimits, kJoints>& limits() const { return limits_; }

  // Axis (unit) and a point on it of each joint at q = 0, in the base frame.
  void zero_pose_axes(std::array<Eigen::Vector3d, kJoints>& axis,
                      std::array<Eigen::Vector3d, kJoints>& point) const;

 private:
  std::string name_;
  std::string tip_;
  std::array<Eigen::Isometry3d, kJoints> before_{};          // fixed transform before joint i
  std::array<Eigen::Vector3d, kJoints> axis_{};              // joint axis in its own frame
  Eigen::Isometry3d after_ = Eigen::Isometry3d::Identity();  // last joint -> tip
  std::array<JointLimits, kJoints> limits_{};
};

// UrdfChain::load + SRS detection: refuses a chain that is not a spherical
// shoulder, revolute elbow and spherical wrist, upright at q = 0, with the
// joint-2 axis along base y, saying which test failed. The tip link is the flange.
RobotModel load_robot_urdf(const std::filesystem::path& file, const std::string& tip = "");

}  // namespace vvs::kin
