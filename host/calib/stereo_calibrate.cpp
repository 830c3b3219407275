#include "host/calib/stereo_calibrate.hpp"

#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "common/atomic_file.hpp"
#include "host/calib/calib_error.hpp"

namespace vvs::calib {
namespace {

struct MonoFit {
  cv::Mat K, D;
  double rms = 0;
  int views = 0;
};

MonoFit calibrate_mono(const Board& board, const std::vector<StereoView>& views, bool left,
                       cv::Size size, const StereoOptions& o) {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  for (const auto& v : views) {
    const auto& d = left ? v.left : v.right;
    if (!d) continue;
    object.push_back(board.corners(d->ids));
    image.push_back(d->image_points);
  }
  MonoFit fit;
  fit.views = static_cast<int>(object.size());
  if (fit.views < o.min_views)
    throw CalibError(std::string(left ? "left" : "right") + " camera: the board was found in " +
                     std::to_string(fit.views) + " of " + std::to_string(views.size()) +
                     " views, need at least " + std::to_string(o.min_views));
  std::vector<cv::Mat> rvecs, tvecs;
  fit.D = cv::Mat::zeros(1, 5, CV_64F);
  fit.rms = cv::calibrateCamera(object, image, size, fit.K, fit.D, rvecs, tvecs,
                                o.fix_k3 ? cv::CALIB_FIX_K3 : 0);
  return fit;
}

camera::Intrinsics intrinsics(const cv::Mat& K, const cv::Mat& D, cv::Size size) {
  camera::Intrinsics c;
  c.fx = K.at<double>(0, 0);
  c.fy = K.at<double>(1, 1);
  c.cx = K.at<double>(0, 2);
  c.cy = K.at<double>(1, 2);
  c.width = size.width;
  c.height = size.height;
  const cv::Mat d = D.reshape(1, 1);
  c.distortion.assign(d.begin<double>(), d.end<double>());
  return c;
}

cv::Mat camera_matrix(const camera::Intrinsics& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

}  // namespace

StereoResult calibrate_stereo(const Board& board, const std::vector<StereoView>& views,
                              cv::Size image_size, const StereoOptions& o) {
  const MonoFit left = calibrate_mono(board, views, true, image_size, o);
  const MonoFit right = calibrate_mono(board, views, false, image_size, o);
  // Pairs: the corners both cameras saw, in the same order on both sides.
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image_l, image_r;
  StereoResult r;
  int both = 0;
  for (const auto& v : views) {
    if (!v.left || !v.right) continue;
    ++both;
    std::vector<cv::Point2f> l, rr;
    std::vector<int> ids;
    for (std::size_t i = 0; i < v.left->ids.size(); ++i)
      for (std::size_t j = 0; j < v.right->ids.size(); ++j)
        if (v.left->ids[i] == v.right->ids[j]) {
          ids.push_back(v.left->ids[i]);
          l.push_back(v.left->image_points[i]);
          rr.push_back(v.right->image_points[j]);
        }
    if (static_cast<int>(ids.size()) < o.min_common_corners) continue;
    object.push_back(board.corners(ids));
    image_l.push_back(std::move(l));
    image_r.push_back(std::move(rr));
    r.views.push_back({v.name, static_cast<int>(ids.size()), 0, 0});
  }
  if (static_cast<int>(object.size()) < o.min_views)
    throw CalibError("stereo: " + std::to_string(object.size()) + " of " +
                     std::to_string(views.size()) + " pairs show the board to both cameras (" +
                     std::to_string(both) + " found in both, at least " +
                     std::to_string(o.min_common_corners) +
                     " corners in common needed), need at least " + std::to_string(o.min_views));
  cv::Mat K1 = left.K.clone(), D1 = left.D.clone(), K2 = right.K.clone(), D2 = right.D.clone();
  cv::Mat R, T, E, F, per_view;
  const int flags = o.refine_jointly
                        ? cv::CALIB_USE_INTRINSIC_GUESS | (o.fix_k3 ? cv::CALIB_FIX_K3 : 0)
                        : cv::CALIB_FIX_INTRINSIC;
  r.stereo_rms_px = cv::stereoCalibrate(
      object, image_l, image_r, K1, D1, K2, D2, image_size, R, T, E, F, per_view, flags,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12));
  for (std::size_t k = 0; k < r.views.size(); ++k) {
    r.views[k].left_rms_px = per_view.at<double>(static_cast<int>(k), 0);
    r.views[k].right_rms_px = per_view.at<double>(static_cast<int>(k), 1);
  }
  r.left_views = left.views;
  r.right_views = right.views;
  r.left_rms_px = left.rms;
  r.right_rms_px = right.rms;
  auto& c = r.calibration;
  c.left = intrinsics(K1, D1, image_size);
  c.right = intrinsics(K2, D2, image_size);
  Eigen::Matrix3d rot;
  Eigen::Vector3d t;
  cv::cv2eigen(R, rot);
  cv::cv2eigen(T, t);
  c.right_T_left.linear() = rot;
  c.right_T_left.translation() = t;  // the board's unit: metres
  c.left_T_right = c.right_T_left.inverse();
  if (!std::isfinite(r.stereo_rms_px))
    throw CalibError("stereo: the fit diverged (non-finite reprojection error)");
  try {
    camera::validate(c, "stereo calibration result");
  } catch (const camera::CalibrationError& e) {
    throw CalibError(std::string(e.what()) +
                     " (the views may not constrain the cameras: "
                     "tilt the board more and cover the image)");
  }
  return r;
}

std::string stereo_calibration_yaml(const camera::StereoCalibration& c,
                                    const std::vector<std::string>& comments) {
  cv::FileStorage fs(
      ".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  for (const auto& line : comments) fs.writeComment(line);
  Eigen::Matrix3d r = c.right_T_left.linear();
  Eigen::Vector3d t_mm = c.right_T_left.translation() * 1e3;  // the file keeps OpenCV's mm
  cv::Mat R, T;
  cv::eigen2cv(r, R);
  cv::eigen2cv(t_mm, T);
  fs << "image_width" << c.left.width << "image_height" << c.left.height;
  fs << "K1" << camera_matrix(c.left) << "D1" << cv::Mat(c.left.distortion, true).reshape(1, 1);
  fs << "K2" << camera_matrix(c.right) << "D2" << cv::Mat(c.right.distortion, true).reshape(1, 1);
  fs << "R" << R << "T" << T;
  return fs.releaseAndGetString();
}

void save_stereo_calibration(const std::filesystem::path& file,
                             const camera::StereoCalibration& calibration,
                             const std::vector<std::string>& comments) {
  write_file_atomically(file, stereo_calibration_yaml(calibration, comments));
}

}  // namespace vvs::calib
