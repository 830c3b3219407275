#pragma once
// Removes lens distortion from camera images so that they match a pure pinhole
// of the same K (see stereo_calibration.hpp for why the renderer stays pinhole).
// The remap tables are built once (set-up); apply() is one cv::remap per image
// (bilinear), into a caller-owned image that keeps its buffer between frames.

#include <opencv2/core.hpp>

#include "host/camera/stereo_calibration.hpp"

namespace vvs::camera {

class Undistorter {
 public:
  explicit Undistorter(const Intrinsics& c);
  // `in` must have the calibrated size; `out` gets the same size and type.
  void apply(const cv::Mat& in, cv::Mat& out) const;
  bool is_identity() const { return identity_; }

 private:
  Intrinsics c_;
  bool identity_ = true;
  cv::Mat map1_, map2_;
};

}  // namespace vvs::camera
