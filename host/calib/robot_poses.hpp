#pragma once
// The robot poses of a hand-eye calibration: one CSV row per board image.
//
//   # anything after '#' on its own line is a comment
//   image,x_mm,y_mm,z_mm,qw,qx,qy,qz
//   pose-00.png,612.5,-40.25,310,0.0087,0.9998,0.0012,-0.0151
//
// Each row is base_T_hand: the pose of the frame the board is fixed to (the
// flange, or the tool frame the controller reports) in the robot base frame:
// its origin in millimetres and its orientation as a unit quaternion, scalar
// first (w, x, y, z), so that p_base = R(q)·p_hand + (x, y, z). Controllers
// that report Euler angles (KUKA's A, B, C; ABB's quaternions are already
// w-first) need converting. `image` names the camera image taken at that pose.
// Set-up only.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace vvs::calib {

struct RobotPose {
  std::string image;
  Eigen::Isometry3d base_T_hand = Eigen::Isometry3d::Identity();  // metres inside
  int line = 0;                                                   // in the file, for messages
};

// Strict: the header line must be exactly as above, every row 8 fields of
// finite numbers, quaternions of norm 1 ± 1e-3 (then normalised), image names
// unique. Throws CalibError "<file>:<line>: <column>: <what>".
std::vector<RobotPose> load_robot_poses(const std::filesystem::path& file);
// Writes the same format (atomically).
void save_robot_poses(const std::filesystem::path& file, const std::vector<RobotPose>& poses);

}  // namespace vvs::calib
