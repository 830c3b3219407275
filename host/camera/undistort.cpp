#include "host/camera/undistort.hpp"

#include <stdexcept>
#include <string>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

namespace vvs::camera {

Undistorter::Undistorter(const Intrinsics& c) : c_(c) {
  for (double d : c.distortion) identity_ = identity_ && d == 0;
  if (identity_) return;
  cv::Mat K;
  cv::eigen2cv(c.K(), K);
  // New camera matrix = K: the undistorted image has exactly the calibrated pinhole.
  cv::initUndistortRectifyMap(K, cv::Mat(c.distortion), cv::Mat(), K, cv::Size(c.width, c.height),
                              CV_16SC2, map1_, map2_);
}

void Undistorter::apply(const cv::Mat& in, cv::Mat& out) const {
  if (in.cols != c_.width || in.rows != c_.height)
    throw std::invalid_argument("undistort: image is " + std::to_string(in.cols) + "x" +
                                std::to_string(in.rows) + ", the calibration " +
                                std::to_string(c_.width) + "x" + std::to_string(c_.height));
  if (identity_) {
    in.copyTo(out);
    return;
  }
  cv::remap(in, out, map1_, map2_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

}  // namespace vvs::camera
