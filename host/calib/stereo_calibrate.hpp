#pragma once
// Stereo calibration from board views: each camera alone (cv::calibrateCamera),
// then both together (cv::stereoCalibrate, by default refining both cameras'
// intrinsics with the extrinsics from the mono results), and the result as the
// FileStorage YAML that camera::load_stereo_calibration reads. Set-up only.
//
// Reprojection errors are RMS distances in pixels between the corners found
// and the corners the fitted model projects: per camera alone, for the stereo
// fit over both cameras' corners (what stereoCalibrate returns), and per view.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "host/calib/board.hpp"
#include "host/camera/stereo_calibration.hpp"

namespace vvs::calib {

// One stereo pair's detections; a side the board was not found in is empty.
struct StereoView {
  std::string name;
  std::optional<BoardDetection> left, right;
};

struct StereoOptions {
  int min_views = 6;           // per camera and for the pair (a plane per view: few views
                               // leave focal length and distance entangled)
  int min_common_corners = 8;  // corners both cameras saw for a pair to count (ChArUco)
  bool fix_k3 = true;          // k1 k2 p1 p2 only: k3 is poorly determined for ordinary
                               // lenses and trades off against k1, k2
  bool refine_jointly = true;  // false: keep the mono intrinsics (CALIB_FIX_INTRINSIC)
};

struct ViewError {
  std::string name;
  int points = 0;  // corners both cameras saw
  double left_rms_px = 0, right_rms_px = 0;
};

struct StereoResult {
  camera::StereoCalibration calibration;
  int left_views = 0, right_views = 0;       // views each camera alone was calibrated from
  double left_rms_px = 0, right_rms_px = 0;  // calibrateCamera, each camera alone
  double stereo_rms_px = 0;                  // stereoCalibrate, over both cameras' corners
  std::vector<ViewError> views;              // the stereo fit, per pair used
};

// Throws CalibError when too few views remain (saying how many were found and
// how many are needed) or the fit is not a valid calibration.
StereoResult calibrate_stereo(const Board& board, const std::vector<StereoView>& views,
                              cv::Size image_size, const StereoOptions& options = {});

// The calibration as OpenCV FileStorage YAML with exactly the keys
// load_stereo_calibration reads (image_width, image_height, K1, D1, K2, D2, R,
// T; T in millimetres), `comments` as '#' lines at the top.
std::string stereo_calibration_yaml(const camera::StereoCalibration& calibration,
                                    const std::vector<std::string>& comments = {});
// Written atomically (common/atomic_file.hpp); throws std::system_error naming the path.
void save_stereo_calibration(const std::filesystem::path& file,
                             const camera::StereoCalibration& calibration,
                             const std::vector<std::string>& comments = {});

}  // namespace vvs::calib
