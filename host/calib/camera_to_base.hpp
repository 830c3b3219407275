#pragma once
// The camera-to-base calibration file that `vvs-calibrate hand-eye` writes and
// the vision server reads: where the left camera stands in the robot base frame
// (base_T_camL; its rotation is the R_L of the PBVS law), with what it was
// calibrated from. Written atomically, read strictly (unknown keys and
// out-of-range values refused; errors name the file and the key).
//
//   # vvs camera-to-base calibration (eye-to-hand)
//   version: 1
//   base_T_camL:                       # maps left-camera coordinates to base ones
//     translation_m: [1.1, 0.1, 0.9]
//     rotation_wxyz: [0.5, -0.5, -0.5, 0.5]  # w x y z, norm 1 within 1e-6
//   hand_T_board:                      # optional: the board on the hand
//     translation_m: [0.03, -0.02, 0.06]
//     rotation_wxyz: [0, 1, 0, 0]
//   board: "chessboard:9x6:25"         # optional, and the rest: the fit's report
//   views: 12
//   reprojection_rms_px: 0.08
//   translation_rms_mm: 0.12
//   rotation_rms_deg: 0.02
//   calibrated_at: "2026-12-12T13:58:00Z"
//
// Set-up I/O only.

#include <filesystem>
#include <optional>
#include <string>

#include <Eigen/Geometry>

namespace vvs::calib {

struct CameraToBase {
  Eigen::Isometry3d base_T_camL = Eigen::Isometry3d::Identity();
  std::optional<Eigen::Isometry3d> hand_T_board;
  std::string board;
  int views = 0;  // 0: not given
  double reprojection_rms_px = 0, translation_rms_mm = 0, rotation_rms_deg = 0;
  std::string calibrated_at;  // UTC, ISO 8601
};

// Throws vvs::ConfigError "<file>: <key>: <what>".
CameraToBase load_camera_to_base_file(const std::filesystem::path& file);
// What the vision server needs: base_T_camL alone (the same checks).
Eigen::Isometry3d load_camera_to_base(const std::filesystem::path& file);
// Throws std::system_error (the old file is then untouched), or
// std::invalid_argument for a transform that is not finite or a bad string.
void save_camera_to_base(const std::filesystem::path& file, const CameraToBase& c);

}  // namespace vvs::calib
