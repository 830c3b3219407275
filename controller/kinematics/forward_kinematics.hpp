#pragma once
// Forward kinematics, the geometric Jacobian and manipulability of a RobotModel.
// Real-time safe: fixed-size Eigen types, no allocation, noexcept.

#include <array>

#include <Eigen/Geometry>

#include "controller/kinematics/robot_model.hpp"

namespace vvs::kin {

using Jacobian = Eigen::Matrix<double, 6, kJoints>;

// One standard-DH link transform Rz(θ) Tz(d) Tx(a) Rx(α).
Eigen::Isometry3d dh_transform(double theta, double d, double a, double alpha) noexcept;

// base_T_dh{0..7}: frame 0 is the base, frame i follows joint i.
void dh_frames(const RobotModel& m, const Joints& q,
               std::array<Eigen::Isometry3d, 8>& frames) noexcept;

Eigen::Isometry3d fk_dh7(const RobotModel& m, const Joints& q) noexcept;
Eigen::Isometry3d fk_flange(const RobotModel& m, const Joints& q) noexcept;
Eigen::Isometry3d fk_tool(const RobotModel& m, const Joints& q) noexcept;

// Geometric Jacobian of the tool centre point in the base frame: rows 0-2 map
// joint rates to linear velocity (m/s), rows 3-5 to angular velocity (rad/s).
Jacobian jacobian_tool(const RobotModel& m, const Joints& q) noexcept;

// Yoshikawa's measure sqrt(det(J·Jᵀ)); 0 at a singularity.
double manipulability(const Jacobian& j) noexcept;

}  // namespace vvs::kin
