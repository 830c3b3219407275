#include "host/camera/stereo_calibration.hpp"

#include <cmath>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

namespace vvs::camera {
namespace {

[[noreturn]] void fail(const std::string& where, const std::string& key, const std::string& what) {
  throw CalibrationError(where + ": " + key + ": " + what);
}

cv::Mat read_matrix(const cv::FileStorage& fs, std::initializer_list<const char*> keys,
                    const std::string& where, int rows, int cols) {
  for (const char* k : keys) {
    const cv::FileNode n = fs[k];
    if (n.empty()) continue;
    cv::Mat m;
    try {
      n >> m;
    } catch (const cv::Exception&) {
      fail(where, k, "expected an OpenCV matrix (!!opencv-matrix)");
    }
    if (m.empty()) fail(where, k, "expected an OpenCV matrix (!!opencv-matrix)");
    m.convertTo(m, CV_64F);
    if (rows > 0 && (m.rows != rows || m.cols != cols)) {
      // A vector may come as a row or a column.
      if (!(m.total() == static_cast<std::size_t>(rows * cols) && (rows == 1 || cols == 1)))
        fail(where, k,
             "expected " + std::to_string(rows) + "x" + std::to_string(cols) + ", got " +
                 std::to_string(m.rows) + "x" + std::to_string(m.cols));
      m = m.reshape(1, rows);
    }
    for (auto it = m.begin<double>(); it != m.end<double>(); ++it)
      if (!std::isfinite(*it)) fail(where, k, "contains a non-finite value");
    return m;
  }
  fail(where, *keys.begin(), "missing");
}

Intrinsics read_camera(const cv::FileStorage& fs, const char* k, const char* alias, const char* d,
                       const std::string& where, int w, int h) {
  const cv::Mat K = read_matrix(fs, {k, alias}, where, 3, 3);
  const cv::Mat D = read_matrix(fs, {d}, where, -1, -1);
  Intrinsics c;
  c.fx = K.at<double>(0, 0);
  c.fy = K.at<double>(1, 1);
  c.cx = K.at<double>(0, 2);
  c.cy = K.at<double>(1, 2);
  c.width = w;
  c.height = h;
  if (K.at<double>(0, 1) != 0 || K.at<double>(1, 0) != 0 || K.at<double>(2, 0) != 0 ||
      K.at<double>(2, 1) != 0 || K.at<double>(2, 2) != 1)
    fail(where, k, "expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]");
  c.distortion.assign(D.begin<double>(), D.end<double>());
  return c;
}

void check_camera(const Intrinsics& c, const std::string& where, const std::string& k,
                  const std::string& d) {
  if (!(c.fx > 0) || !(c.fy > 0))
    fail(where, k,
         "focal lengths must be positive, got fx " + std::to_string(c.fx) + ", fy " +
             std::to_string(c.fy));
  if (!(c.cx > 0 && c.cx < c.width && c.cy > 0 && c.cy < c.height))
    fail(where, k,
         "principal point (" + std::to_string(c.cx) + ", " + std::to_string(c.cy) +
             ") outside the " + std::to_string(c.width) + "x" + std::to_string(c.height) +
             " image");
  const auto n = c.distortion.size();
  if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
    fail(where, d, "expected 4, 5, 8, 12 or 14 coefficients, got " + std::to_string(n));
  for (double v : c.distortion)
    if (!std::isfinite(v)) fail(where, d, "contains a non-finite value");
}

}  // namespace

Eigen::Matrix3d Intrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

void validate(const StereoCalibration& c, const std::string& where) {
  if (c.left.width != c.right.width || c.left.height != c.right.height)
    fail(where, "image size", "both cameras must have the same image size");
  if (c.left.width < 16 || c.left.height < 16 || c.left.width > 16384 || c.left.height > 16384)
    fail(where, "image size",
         "expected 16..16384 pixels each way, got " + std::to_string(c.left.width) + "x" +
             std::to_string(c.left.height));
  check_camera(c.left, where, "K1", "D1");
  check_camera(c.right, where, "K2", "D2");
  const Eigen::Matrix3d R = c.right_T_left.linear();
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho > 1e-4 || R.determinant() < 0)
    fail(where, "R",
         "not a rotation (|RᵀR - I| = " + std::to_string(ortho) + ", det " +
             std::to_string(R.determinant()) + "); orthonormalise it (SVD: U·Vᵀ)");
  const double b = c.baseline_m();
  if (!(b > 1e-3 && b < 10))
    fail(where, "T", "baseline " + std::to_string(b * 1e3) + " mm outside 1 mm .. 10 m");
}

StereoCalibration load_stereo_calibration(const std::filesystem::path& file) {
  const std::string where = file.string();
  if (!std::filesystem::exists(file)) throw CalibrationError(where + ": no such calibration file");
  cv::FileStorage fs;
  try {
    if (!fs.open(file.string(), cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML))
      throw CalibrationError(where + ": cannot be read as OpenCV FileStorage YAML");
  } catch (const cv::Exception& e) {
    throw CalibrationError(where + ": not valid OpenCV FileStorage YAML (" + e.msg + ")");
  }
  int w = 0, h = 0;
  if (!fs["image_width"].empty() && !fs["image_height"].empty()) {
    w = static_cast<int>(fs["image_width"]);
    h = static_cast<int>(fs["image_height"]);
  } else if (const cv::FileNode s = fs["image_size"]; s.isSeq() && s.size() == 2) {
    w = static_cast<int>(s[0]);
    h = static_cast<int>(s[1]);
  } else {
    fail(where, "image size", "missing (image_width and image_height, or image_size: [w, h])");
  }
  StereoCalibration c;
  c.left = read_camera(fs, "K1", "M1", "D1", where, w, h);
  c.right = read_camera(fs, "K2", "M2", "D2", where, w, h);
  const cv::Mat R = read_matrix(fs, {"R"}, where, 3, 3);
  const cv::Mat T = read_matrix(fs, {"T"}, where, 3, 1);
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  cv::cv2eigen(R, r);
  cv::cv2eigen(T, t);
  c.right_T_left.linear() = r;
  c.right_T_left.translation() = t * 1e-3;  // mm -> m
  validate(c, where);
  c.left_T_right = c.right_T_left.inverse();
  return c;
}

}  // namespace vvs::camera
