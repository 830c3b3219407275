#pragma once
// Eye-to-hand calibration: the cameras stand still, the robot carries a board.
// From N robot poses base_T_hand_i and the left camera's view of the board at
// each, it finds
//   base_T_camL   the left camera in the robot base frame (its rotation is the
//                 R_L of the PBVS law), and
//   hand_T_board  the board on the hand,
// both unknown and fixed, from the loop that every pose closes:
//   base_T_hand_i · hand_T_board = base_T_camL · camL_T_board_i
// where camL_T_board_i is the board seen by the camera (solvePnP, IPPE then
// Levenberg-Marquardt). OpenCV's robot-world/hand-eye solver
// (cv::calibrateRobotWorldHandEye, Shah's method) solves cTw·wTb = cTg·gTb for
// an eye-in-hand camera c looking at a world target w; the loop above, inverted,
//   board_T_camL_i · camL_T_base = board_T_hand · hand_T_base_i
// is that equation with c = board, w = camL, g = hand, b = base, so it is
// given the inverses board_T_camL_i and hand_T_base_i and returns camL_T_base
// and board_T_hand. That closed form is then refined jointly: the
// maximum-likelihood fit of every corner through the whole chain,
//   u_ij = project(K, D, base_T_camL⁻¹ · base_T_hand_i · exp(ε_i) · hand_T_board · P_j),
// where ε_i is a small correction of robot pose i, held to the robot's stated
// accuracy (HandEyeOptions). Trusting the robot exactly (ε = 0) made robot
// noise of 0.05 mm tilt both transforms by 0.13 degrees in the tests (a joint
// turn of the two is barely seen in the image), five times worse than the
// closed form; with the correction the fit keeps about the closed form's
// rotation error and halves its translation error (eight seeds of the test
// scene: 0.03..0.22 mm, at most 0.026 deg). Set-up only.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "host/calib/board.hpp"
#include "host/camera/stereo_calibration.hpp"

namespace vvs::calib {

struct HandEyeView {
  std::string name;
  Eigen::Isometry3d base_T_hand = Eigen::Isometry3d::Identity();
  BoardDetection detection;  // in the left camera's (distorted) image
};

struct HandEyeOptions {
  int min_views = 4;
  double min_rotation_deg = 10;    // the largest rotation between two poses must reach this
  double min_second_axis_deg = 3;  // RMS spread of the rotations about their second axis
  bool refine = true;              // false: the closed form only
  // How far the robot's reported poses may be off (1 sigma, per axis): the
  // refinement weighs them against the corners with these.
  double robot_translation_mm = 0.05;
  double robot_rotation_deg = 0.01;
};

struct HandEyeViewReport {
  std::string name;
  int points = 0;
  double pnp_rms_px = 0;  // the board pose fitted to this view alone
  double rms_px = 0;      // through the calibrated chain
  // The board's pose in the base two ways (the robot chain and the camera);
  // how far apart they are.
  double translation_mm = 0, rotation_deg = 0;
};

struct HandEyeResult {
  Eigen::Isometry3d base_T_camL = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d hand_T_board = Eigen::Isometry3d::Identity();
  double rms_px = 0;  // every corner through the chain
  double translation_rms_mm = 0, rotation_rms_deg = 0;
  std::vector<HandEyeViewReport> views;
};

// Throws CalibError when the poses cannot determine the calibration: too few,
// the hand hardly rotating, or every rotation between poses about one axis
// (then the camera's offset along that axis is not observable).
void check_hand_eye_motion(const std::vector<Eigen::Isometry3d>& base_T_hand,
                           const HandEyeOptions& options = {});

// `left`: the left camera's intrinsics and distortion (from the stereo
// calibration). Throws CalibError (motion, too few views, a failed fit).
HandEyeResult calibrate_hand_eye(const Board& board, const camera::Intrinsics& left,
                                 const std::vector<HandEyeView>& views,
                                 const HandEyeOptions& options = {});

}  // namespace vvs::calib
