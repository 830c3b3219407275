#pragma once
// Synthetic camera images of a calibration board at a known pose, for the tests
// and `vvs-calibrate synth`: ground truth to check calibration against.
//
// How a pixel is made (exact for a plane, distortion included): each pixel is
// the mean of SxS point samples (a sensor integrates over its pixel; point
// samples alias the board's sharp edges). A sample at distorted pixel (u, v) is
// undistorted to its normalised ray with cv::undistortPoints (iterated to
// 1e-10), the ray is intersected with the board plane z = 0 and the printed
// board (draw_board, 200 texels per square) is read there bilinearly. Samples
// whose ray misses the board's front side see a flat background. Then a small
// Gaussian blur (optics) and Gaussian noise (sensor), rounded to 8 bits.
// (A pinhole warpPerspective followed by a distorting remap would interpolate
// twice, and the second pass on already anti-aliased edges shifts them; one
// lookup per sample along the true ray has no such error.)
// The rays depend on the camera only, so they are computed once per renderer
// (about a second for 640x480 at S = 3). Not real-time safe; a render then
// takes a few tens of milliseconds.

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "host/calib/board.hpp"
#include "host/camera/stereo_calibration.hpp"

namespace vvs::calib {

struct RenderOptions {
  int supersample = 3;      // S: SxS samples per pixel
  double black = 30;        // grey level of the printed black
  double white = 215;       // and of the white paper
  double background = 110;  // what lies beyond the board
  double blur_sigma_px = 0.5;
  double noise_sigma = 1.5;  // grey levels
};

class BoardRenderer {
 public:
  // `camera` with its distortion (OpenCV's model, any supported length).
  BoardRenderer(const Board& board, const camera::Intrinsics& camera, RenderOptions options = {});

  // The 8-bit grey image of the board at `camera_T_board`; `seed` fixes the noise.
  cv::Mat render(const Eigen::Isometry3d& camera_T_board, std::uint64_t seed) const;

  const camera::Intrinsics& camera() const { return camera_; }

 private:
  Board board_;
  camera::Intrinsics camera_;
  RenderOptions options_;
  BoardImage print_;
  cv::Mat texture_;  // CV_32F grey levels of the print
  cv::Mat rays_;     // CV_32FC2: the normalised undistorted ray of every sample
};

// Where the board's corners `ids` appear (cv::projectPoints with the camera's
// distortion); `in_front` is false when some corner is not in front of the camera.
std::vector<cv::Point2f> project_corners(const Board& board, const camera::Intrinsics& camera,
                                         const Eigen::Isometry3d& camera_T_board,
                                         const std::vector<int>& ids, bool* in_front = nullptr);

// Whether the whole printed area (corners and outer squares) lies in front of
// the camera and at least `margin_px` inside its image.
bool board_in_view(const Board& board, const camera::Intrinsics& camera,
                   const Eigen::Isometry3d& camera_T_board, double margin_px);

}  // namespace vvs::calib
