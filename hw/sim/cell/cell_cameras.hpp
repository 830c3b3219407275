#pragma once
// The cell's stereo cameras: from the arm's joint positions (the drives'
// actual positions) the hand's pose by forward kinematics, ObjectM through the
// grasp, ObjectF at rest or moving along its scripted path; both rendered for
// the calibrated rig (host/synth/stereo_scene.hpp: background, sensor pixel
// integration, noise) and published, timestamped, to shared memory as a
// camera would deliver them. Each published frame's ground truth is returned
// (and logged by the caller).
//
// Thread rule: the GL context's thread (it renders); one caller.

#include <array>
#include <cstdint>
#include <memory>
#include <optional>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "controller/kinematics/robot_model.hpp"
#include "host/render/gl_context.hpp"
#include "host/synth/stereo_scene.hpp"
#include "hw/sim/cell/cell_config.hpp"
#include "proto/shm_frames.hpp"

namespace vvs::cell {

struct CellTruth {
  std::uint64_t frame = 0;      // the shared-memory frame index
  std::int64_t capture_ns = 0;  // CLOCK_REALTIME, as published
  double scene_time_s = 0;      // since the cameras started
  std::array<double, 7> joints_rad{};
  Eigen::Isometry3d base_T_hand = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d left_T_m = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d left_T_f = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d f_T_m() const { return left_T_f.inverse() * left_T_m; }
};

// What the fault script does to the pictures.
struct CameraEffects {
  bool occluded = false;              // a bar in front of ObjectM
  std::optional<std::string> motion;  // ObjectF's path overridden (e.g. leave-view)
  double motion_start_s = 0;
};

class CellCameras {
 public:
  CellCameras(const CellConfig& config, const kin::RobotModel& robot, render::GlContext& gl);
  // Renders the arm at `joints` at scene time t and publishes the pair.
  const CellTruth& shoot(const std::array<double, 7>& joints_rad, double t_s,
                         const CameraEffects& effects);
  // A sign of life while no frame is published (a camera dropout).
  void heartbeat() { writer_.heartbeat(); }
  const std::string& shm_name() const { return writer_.name(); }
  const camera::StereoCalibration& rig() const { return scene_.rig(); }
  // Where ObjectF is at scene time t in Σ_L (its path), without rendering.
  Eigen::Isometry3d object_f(double t_s, const CameraEffects& effects) const;

 private:
  CellConfig config_;
  const kin::RobotModel& robot_;
  synth::StereoScene scene_;
  proto::ShmFrameWriter writer_;
  Eigen::Isometry3d left_T_f0_;
  cv::Mat left_, right_;
  std::vector<Eigen::Isometry3d> poses_;
  CellTruth truth_;
};

}  // namespace vvs::cell
