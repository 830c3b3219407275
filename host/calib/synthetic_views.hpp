#pragma once
// Board poses with known ground truth for synthetic calibration data (the tests
// and `vvs-calibrate synth`): varied, fully visible views of a board for a
// stereo rig, and a robot carrying a board before a fixed camera (eye-to-hand).
// Deterministic for a seed (own uniform draws from std::mt19937_64, whose
// output the standard fixes, unlike std::uniform_real_distribution's).

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "host/calib/board.hpp"
#include "host/camera/stereo_calibration.hpp"

namespace vvs::calib {

// `count` poses camL_T_board that both cameras see whole (8 px inside the
// image), tilted up to about 35 degrees about both board axes and turned up to
// 25 degrees in plane, around the point where the optical axes pass closest.
// Throws CalibError if the board cannot be placed (too big for the rig).
std::vector<Eigen::Isometry3d> stereo_board_poses(const Board& board,
                                                  const camera::StereoCalibration& rig, int count,
                                                  std::uint64_t seed);

struct HandEyeScene {
  Eigen::Isometry3d base_T_camL = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d hand_T_board = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Isometry3d> base_T_hand;   // one robot pose per view
  std::vector<Eigen::Isometry3d> camL_T_board;  // = base_T_camL⁻¹ · base_T_hand · hand_T_board
};

// A fixed camera 1.1 m from the robot base looking down at the work area, a
// board on the flange (offset and turned), and `count` hand poses that show the
// whole board to `left`, rotated about varied axes. With `one_axis` every
// rotation between poses is about the hand's z axis (a degenerate set).
HandEyeScene hand_eye_scene(const Board& board, const camera::Intrinsics& left, int count,
                            std::uint64_t seed, bool one_axis = false);

}  // namespace vvs::calib
