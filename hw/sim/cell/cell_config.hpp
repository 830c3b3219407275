#pragma once
// The simulated cell's layout and cameras (hw/models/cells/*.yaml): which arm, which
// stereo rig where, the grasp that holds ObjectM, where ObjectF stands and how
// it moves, the arm's start joints, and the cameras' rate, noise and output.
// Read strictly (ConfigFile); set-up only.

#include <array>
#include <filesystem>
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "common/config_reader.hpp"
#include "controller/kinematics/robot_model.hpp"
#include "host/render/shading.hpp"

namespace vvs::cell {

struct CellConfig {
  std::filesystem::path robot, stereo, object_m, object_f;
  Eigen::Isometry3d base_T_left = Eigen::Isometry3d::Identity();  // camera-to-base
  Eigen::Isometry3d hand_T_m = Eigen::Isometry3d::Identity();     // the grasp
  Eigen::Isometry3d base_T_f = Eigen::Isometry3d::Identity();     // ObjectF at rest
  std::string motion = "static";                                  // synth/motion.hpp, in Σ_L
  double motion_start_s = 0;
  std::array<double, 7> start_joints_rad{};
  // ObjectM's pose in ObjectF's frame at power-on (start_m_in_f): the arm starts
  // there, start_joints_rad then only choosing the elbow (arm angle, branch).
  std::optional<Eigen::Isometry3d> start_m_in_f;
  double fps = 25;
  std::array<double, 2> noise{2, 2};
  int supersample = 3;
  std::uint64_t seed = 1;
  std::string shared_memory = "/vvs-frames-cell";
  // The cameras' view of the cell (cameras.look): its light (direction here in
  // Σ_L; the file gives it in the robot base frame), and parts drawn in a
  // uniform colour each. Unset, the estimators' own headlight model.
  render::Shading shading;
  bool untextured = false;
};

// Throws vvs::ConfigError naming the file and key.
CellConfig load_cell_config(const std::filesystem::path& file);

// The arm's joints at power-on: start_joints_rad, or, with start_m_in_f, the
// analytic IK of the hand that puts ObjectM there, at start_joints_rad's arm
// angle and branch. Throws std::runtime_error naming the key when it is out of
// reach or outside the joint limits.
std::array<double, 7> start_joints(const CellConfig& cell, const kin::RobotModel& robot);

}  // namespace vvs::cell
