#include "host/calib/board_renderer.hpp"

#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "host/calib/calib_error.hpp"

namespace vvs::calib {
namespace {

cv::Mat camera_matrix(const camera::Intrinsics& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

cv::Mat distortion(const camera::Intrinsics& c) {
  if (c.distortion.empty()) return cv::Mat::zeros(1, 5, CV_64F);
  return cv::Mat(c.distortion, true).reshape(1, 1);
}

void to_rvec_tvec(const Eigen::Isometry3d& x, cv::Mat& rvec, cv::Mat& tvec) {
  cv::Mat r;
  cv::eigen2cv(Eigen::Matrix3d(x.linear()), r);
  cv::Rodrigues(r, rvec);
  cv::eigen2cv(Eigen::Vector3d(x.translation()), tvec);
}

// Projects `object` (board frame); false if some point is not in front of the camera.
bool project(const std::vector<cv::Point3f>& object, const camera::Intrinsics& camera,
             const Eigen::Isometry3d& camera_T_board, std::vector<cv::Point2f>& image) {
  bool in_front = true;
  for (const auto& p : object)
    if ((camera_T_board * Eigen::Vector3d(p.x, p.y, p.z)).z() <= 1e-3) in_front = false;
  image.clear();
  if (object.empty()) return in_front;
  cv::Mat rvec, tvec;
  to_rvec_tvec(camera_T_board, rvec, tvec);
  cv::projectPoints(object, rvec, tvec, camera_matrix(camera), distortion(camera), image);
  return in_front;
}

}  // namespace

BoardRenderer::BoardRenderer(const Board& board, const camera::Intrinsics& camera,
                             RenderOptions options)
    : board_(board), camera_(camera), options_(options) {
  if (options_.supersample < 1 || options_.supersample > 8)
    throw CalibError("BoardRenderer: supersample must be 1..8");
  if (camera_.width < 16 || camera_.height < 16)
    throw CalibError("BoardRenderer: the camera has no image size");
  print_ = draw_board(board_, 200, 1.0);
  print_.image.convertTo(texture_, CV_32F, (options_.white - options_.black) / 255.0,
                         options_.black);
  const int s = options_.supersample;
  const int w = camera_.width * s, h = camera_.height * s;
  cv::Mat pixels(h * w, 1, CV_64FC2);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i)  // sample centres inside pixel (i / s, j / s)
      pixels.at<cv::Vec2d>(j * w + i) = {(i + 0.5) / s - 0.5, (j + 0.5) / s - 0.5};
  cv::Mat normalised;
  cv::undistortPoints(
      pixels, normalised, camera_matrix(camera_), distortion(camera_), cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-10));
  normalised.reshape(2, h).convertTo(rays_, CV_32FC2);
}

cv::Mat BoardRenderer::render(const Eigen::Isometry3d& camera_T_board, std::uint64_t seed) const {
  // Board-frame point of a ray λ·d: p = Rᵀ(λ·d − t), on the plane when its z is 0.
  const Eigen::Matrix3d rt = camera_T_board.linear().transpose();
  const Eigen::Vector3d t = camera_T_board.translation();
  const Eigen::Vector3d n = rt.row(2).transpose();  // the board normal in the camera frame
  const double n_t = n.dot(t);
  const double ppm = print_.pixels_per_metre;
  cv::Mat map(rays_.size(), CV_32FC2);
  for (int j = 0; j < rays_.rows; ++j) {
    const auto* ray = rays_.ptr<cv::Vec2f>(j);
    auto* out = map.ptr<cv::Vec2f>(j);
    for (int i = 0; i < rays_.cols; ++i) {
      const Eigen::Vector3d d(ray[i][0], ray[i][1], 1.0);
      const double n_d = n.dot(d);
      // Only the printed side (facing the camera, n·d > 0 with z into the board) is seen.
      const double lambda = n_d > 1e-12 ? n_t / n_d : -1;
      if (!(lambda > 0)) {
        out[i] = {-1e6f, -1e6f};
        continue;
      }
      const Eigen::Vector3d p = rt * (lambda * d - t);
      out[i] = {static_cast<float>((p.x() - print_.origin.x) * ppm - 0.5),
                static_cast<float>((p.y() - print_.origin.y) * ppm - 0.5)};
    }
  }
  cv::Mat samples, image;
  cv::remap(texture_, samples, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(options_.background));
  // INTER_AREA by a whole factor is the exact mean of each SxS block.
  cv::resize(samples, image, cv::Size(camera_.width, camera_.height), 0, 0, cv::INTER_AREA);
  if (options_.blur_sigma_px > 0)
    cv::GaussianBlur(image, image, cv::Size(), options_.blur_sigma_px);
  if (options_.noise_sigma > 0) {
    cv::Mat noise(image.size(), CV_32F);
    cv::RNG rng(seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, options_.noise_sigma);
    image += noise;
  }
  cv::Mat grey;
  image.convertTo(grey, CV_8U);  // rounds and saturates
  return grey;
}

std::vector<cv::Point2f> project_corners(const Board& board, const camera::Intrinsics& camera,
                                         const Eigen::Isometry3d& camera_T_board,
                                         const std::vector<int>& ids, bool* in_front) {
  std::vector<cv::Point2f> image;
  const bool front = project(board.corners(ids), camera, camera_T_board, image);
  if (in_front != nullptr) *in_front = front;
  return image;
}

bool board_in_view(const Board& board, const camera::Intrinsics& camera,
                   const Eigen::Isometry3d& camera_T_board, double margin_px) {
  // A 9x9 grid over the printed area: its outline, and points inside it (the
  // lens distortion can bend an edge out of the image between its ends).
  const cv::Point2d a = board.area_min(), b = board.area_max();
  std::vector<cv::Point3f> object;
  for (int j = 0; j <= 8; ++j)
    for (int i = 0; i <= 8; ++i)
      object.emplace_back(static_cast<float>(a.x + (b.x - a.x) * i / 8),
                          static_cast<float>(a.y + (b.y - a.y) * j / 8), 0.f);
  std::vector<cv::Point2f> image;
  if (!project(object, camera, camera_T_board, image)) return false;
  for (const auto& q : image)
    if (q.x < margin_px || q.y < margin_px || q.x > camera.width - 1 - margin_px ||
        q.y > camera.height - 1 - margin_px)
      return false;
  return true;
}

}  // namespace vvs::calib
