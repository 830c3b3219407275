#include "host/estimate/paper_math.hpp"

#include <cmath>

namespace vvs::estimate {

double noise_variance(const cv::Mat& previous, const cv::Mat& current, const cv::Rect& roi) {
  const cv::Rect r = roi & cv::Rect(0, 0, current.cols, current.rows);
  if (r.area() == 0 || previous.size() != current.size()) return 0;
  const double ssd = cv::norm(previous(r), current(r), cv::NORM_L2SQR);
  return ssd / (2.0 * r.area());
}

std::array<double, 2> camera_weights(double vl, double vr) {
  if (!(vl + vr > 0)) return {0.5, 0.5};
  return {vr / (vl + vr), vl / (vl + vr)};
}

HybridDepth hybrid_depth_paper(const Eigen::Isometry3d& lr, double xl, double yl, double xr,
                               double yr) {
  const Eigen::Matrix3d& R = lr.linear();
  const Eigen::Vector3d T = lr.translation();
  HybridDepth h;
  const double den = R(0, 2) + R(1, 2);
  if (std::abs(den) < 1e-6) return h;
  h.z_right = (xl + yl - T(0) - T(1) - (R(0, 0) + R(1, 0)) * xr - (R(0, 1) + R(1, 1)) * yr) / den;
  h.z_left = R(2, 0) * xr + R(2, 1) * yr + R(2, 2) * h.z_right + T(2);
  h.ok = true;
  return h;
}

HybridDepth hybrid_depth_lsq(const Eigen::Isometry3d& lr, double xl, double yl, double xr,
                             double yr) {
  const Eigen::Matrix3d& R = lr.linear();
  const Eigen::Vector3d T = lr.translation();
  // Unknowns (z_L, z_R): row i of  p^L − R p^R − T = 0.
  Eigen::Matrix<double, 3, 2> A;
  Eigen::Vector3d b;
  const double known_l[3] = {xl, yl, 0};
  for (int i = 0; i < 3; ++i) {
    A(i, 0) = i == 2 ? 1 : 0;
    A(i, 1) = -R(i, 2);
    b(i) = R(i, 0) * xr + R(i, 1) * yr + T(i) - known_l[i];
  }
  HybridDepth h;
  const Eigen::Matrix2d n = A.transpose() * A;
  if (std::abs(n.determinant()) < 1e-12) return h;
  const Eigen::Vector2d z = n.ldlt().solve(A.transpose() * b);
  h.z_left = z(0);
  h.z_right = z(1);
  h.ok = z.allFinite();
  return h;
}

}  // namespace vvs::estimate
