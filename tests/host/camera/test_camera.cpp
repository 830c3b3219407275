// The camera model: the shipped paper rig, OpenCV's conventions, validation
// of broken calibration files, pinhole projection against cv::projectPoints,
// and undistortion that turns a distorted image into the pinhole one.
#include <cmath>
#include <fstream>
#include <numbers>

#include <Eigen/Dense>  // before OpenCV's Eigen bridge
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "host/camera/stereo_calibration.hpp"
#include "host/camera/undistort.hpp"
#include "support/temp_dir.hpp"

namespace vvs::camera {
namespace {

const std::filesystem::path kPaperRig = VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml";

TEST(StereoCalibration, ThePaperRigIsTheOrthonormalisedPaperMatrix) {
  const auto c = load_stereo_calibration(kPaperRig);
  EXPECT_EQ(c.left.width, 640);
  EXPECT_EQ(c.left.height, 480);
  EXPECT_NEAR(c.baseline_m(), 0.33405, 1e-4);
  // The paper's R_R^L (sign of the first element fixed), orthonormalised by SVD,
  // and T_R^L in mm: p^L = R_R^L p^R + T_R^L.
  Eigen::Matrix3d printed;
  printed << 0.82, 0.10, 0.57, -0.31, 0.90, 0.29, -0.48, -0.41, 0.77;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(printed, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d R_RL = svd.matrixU() * svd.matrixV().transpose();
  EXPECT_LT((c.left_T_right.linear() - R_RL).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((c.left_T_right.translation() * 1e3 - Eigen::Vector3d(-270.51, -150.15, 125.98))
                .cwiseAbs()
                .maxCoeff(),
            1e-5);
  // Verged about 39.5 deg: the right optical axis seen from the left camera.
  const double verge = std::acos((c.left_T_right.linear() * Eigen::Vector3d::UnitZ()).z());
  EXPECT_NEAR(verge * 180 / std::numbers::pi, 39.5, 0.05);
  // A point 500 mm in front of the left camera lies near the right optical axis.
  const Eigen::Vector3d p_r = c.right_T_left * Eigen::Vector3d(0, 0, 0.5);
  const Eigen::Vector2d uv = c.right.project(p_r);
  EXPECT_LT(std::abs(uv.x() - 319.5), 120);
  EXPECT_LT(std::abs(uv.y() - 239.5), 120);
}

TEST(StereoCalibration, PinholeProjectionEqualsOpenCvs) {
  const auto c = load_stereo_calibration(kPaperRig);
  std::vector<cv::Point3d> pts;
  for (double x : {-0.1, 0.0, 0.07})
    for (double y : {-0.05, 0.03})
      for (double z : {0.4, 0.5, 0.8}) pts.emplace_back(x, y, z);
  cv::Mat K;
  cv::eigen2cv(c.left.K(), K);
  std::vector<cv::Point2d> cv_uv;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, cv::Mat(), cv_uv);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto uv = c.left.project({pts[i].x, pts[i].y, pts[i].z});
    EXPECT_NEAR(uv.x(), cv_uv[i].x, 1e-9);
    EXPECT_NEAR(uv.y(), cv_uv[i].y, 1e-9);
  }
}

// A copy of the paper rig with one line replaced.
std::filesystem::path broken(const test::TempDir& dir, const std::string& from,
                             const std::string& to) {
  std::ifstream in(kPaperRig);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("test: no '" + from + "' in the rig");
  text.replace(at, from.size(), to);
  const auto p = dir.path() / "broken.yaml";
  std::ofstream(p) << text;
  return p;
}

std::string error_of(const std::filesystem::path& p) {
  try {
    load_stereo_calibration(p);
  } catch (const CalibrationError& e) {
    return e.what();
  }
  return "";
}

TEST(StereoCalibration, BrokenFilesGiveClearErrors) {
  test::TempDir dir;
  const auto has = [](const std::string& e, const std::string& what) {
    return e.find(what) != std::string::npos;
  };
  auto e = error_of(dir.path() / "absent.yaml");
  EXPECT_TRUE(has(e, "no such calibration file")) << e;
  e = error_of(
      broken(dir, "data: [ 800., 0., 319.5, 0., 800.", "data: [ -800., 0., 319.5, 0., 800."));
  EXPECT_TRUE(has(e, "K1: focal lengths must be positive")) << e;
  e = error_of(broken(dir, "0.818231023, -0.311225737", "0.9, -0.311225737"));
  EXPECT_TRUE(has(e, "R: not a rotation")) << e;
  EXPECT_TRUE(has(e, "orthonormalise")) << e;
  e = error_of(broken(dir, "image_width: 640", "image_width: 300"));
  EXPECT_TRUE(has(e, "principal point (319.500000, 239.500000) outside the 300x480 image")) << e;
  e = error_of(broken(dir, "image_height: 480\n", ""));
  EXPECT_TRUE(has(e, "image size: missing")) << e;
  e = error_of(broken(
      dir, "D2: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]",
      "D2: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n   data: [ 0., 0., 0. ]"));
  EXPECT_TRUE(has(e, "D2: expected 4, 5, 8, 12 or 14 coefficients, got 3")) << e;
  e = error_of(broken(dir, "T: !!opencv-matrix", "Tx: !!opencv-matrix"));
  EXPECT_TRUE(has(e, "T: missing")) << e;
  e = error_of(broken(dir, "data: [ 235.502776, 215.030687, 99.457977 ]", "data: [ 0., 0., 0. ]"));
  EXPECT_TRUE(has(e, "T: baseline 0.000000 mm outside")) << e;
  e = error_of(broken(dir, "%YAML:1.0", "%YAML:1.0\n[unclosed"));
  EXPECT_FALSE(e.empty());
}

TEST(Undistorter, TurnsADistortedImageIntoThePinholeOne) {
  Intrinsics c;
  c.fx = c.fy = 600;
  c.cx = 319.5;
  c.cy = 239.5;
  c.width = 640;
  c.height = 480;
  c.distortion = {-0.25, 0.08, 0.001, -0.0005, 0.0};
  cv::Mat K;
  cv::eigen2cv(c.K(), K);
  // Dots at known 3D points, drawn where the distorting lens puts them.
  std::vector<cv::Point3d> pts = {
      {-0.2, -0.15, 0.5}, {0.18, 0.12, 0.5}, {0.0, 0.0, 0.5}, {0.22, -0.14, 0.55}};
  std::vector<cv::Point2d> distorted;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, cv::Mat(c.distortion),
                    distorted);
  cv::Mat img(c.height, c.width, CV_32F, cv::Scalar(0));
  for (const auto& d : distorted)
    cv::circle(img, d * 16, 5 * 16, cv::Scalar(1), cv::FILLED, cv::LINE_AA, 4);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.5);
  Undistorter u(c);
  ASSERT_FALSE(u.is_identity());
  cv::Mat out;
  u.apply(img, out);
  for (const auto& p : pts) {
    // The dot's centroid in the undistorted image is where the pinhole puts it.
    const Eigen::Vector2d want = c.project({p.x, p.y, p.z});
    const cv::Rect roi(static_cast<int>(want.x()) - 12, static_cast<int>(want.y()) - 12, 25, 25);
    const cv::Moments m = cv::moments(out(roi));
    ASSERT_GT(m.m00, 1.0);
    EXPECT_NEAR(roi.x + m.m10 / m.m00, want.x(), 0.25);
    EXPECT_NEAR(roi.y + m.m01 / m.m00, want.y(), 0.25);
  }
  cv::Mat small(100, 100, CV_8U);
  EXPECT_THROW(u.apply(small, out), std::invalid_argument);
}

}  // namespace
}  // namespace vvs::camera
