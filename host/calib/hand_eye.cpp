#include "host/calib/hand_eye.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "common/units.hpp"
#include "host/calib/calib_error.hpp"

namespace vvs::calib {
namespace {

Eigen::Isometry3d from_cv(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rot;
  Eigen::Vector3d t;
  cv::cv2eigen(r, rot);
  cv::cv2eigen(tvec.reshape(1, 3), t);
  Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
  x.linear() = rot;
  x.translation() = t;
  return x;
}

void to_cv(const Eigen::Isometry3d& x, cv::Mat& rvec, cv::Mat& tvec) {
  cv::Mat r;
  cv::eigen2cv(Eigen::Matrix3d(x.linear()), r);
  cv::Rodrigues(r, rvec);
  cv::eigen2cv(Eigen::Vector3d(x.translation()), tvec);
}

// x · (a small motion): rotation vector d[0..2], translation d[3..5], in x's frame.
Eigen::Isometry3d moved(const Eigen::Isometry3d& x, const double* d) {
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w(d[0], d[1], d[2]);
  if (const double a = w.norm(); a > 0) delta.linear() = Eigen::AngleAxisd(a, w / a).matrix();
  delta.translation() = Eigen::Vector3d(d[3], d[4], d[5]);
  return x * delta;
}

double angle_deg(const Eigen::Matrix3d& r) {
  return Eigen::AngleAxisd(r).angle() * vvs::kDegPerRad;
}

std::string vector_text(const Eigen::Vector3d& v) {
  char s[96];
  std::snprintf(s, sizeof s, "[%.2f, %.2f, %.2f]", v.x(), v.y(), v.z());
  return s;
}

// The reprojection of every corner through base_T_camL⁻¹ · base_T_hand_i · hand_T_board.
struct Chain {
  const std::vector<HandEyeView>& views;
  std::vector<std::vector<cv::Point3f>> object;
  cv::Mat K, D;
  std::vector<int> first;  // index of view i's first residual
  int residual_count = 0;

  // 2 residuals (projected − found, pixels) per corner of view i into out[0..].
  void view_residuals(std::size_t i, const Eigen::Isometry3d& cam_T_board, double* out) const {
    cv::Mat rvec, tvec;
    std::vector<cv::Point2f> projected;
    to_cv(cam_T_board, rvec, tvec);
    cv::projectPoints(object[i], rvec, tvec, K, D, projected);
    for (std::size_t j = 0; j < projected.size(); ++j) {
      *out++ = projected[j].x - views[i].detection.image_points[j].x;
      *out++ = projected[j].y - views[i].detection.image_points[j].y;
    }
  }
  void residuals(const Eigen::Isometry3d& base_T_cam, const Eigen::Isometry3d& hand_T_board,
                 Eigen::VectorXd& r) const {
    r.resize(residual_count);
    const Eigen::Isometry3d cam_T_base = base_T_cam.inverse();
    for (std::size_t i = 0; i < views.size(); ++i)
      view_residuals(i, cam_T_base * views[i].base_T_hand * hand_T_board, r.data() + first[i]);
  }
};

// The maximum-likelihood fit when both the corners and the robot poses are
// noisy (hand_eye.hpp says why): unknowns base_T_camL, hand_T_board and a small
// correction ε_i of every robot pose (base_T_hand_i · exp(ε_i)); cost
//   Σ |reprojection / σ_px|² + Σ |ε_i / σ_robot|².
// Levenberg-Marquardt with a numerical Jacobian (12 + 6N unknowns, a few
// hundred corners: small and dense, and hard to get wrong).
struct Noise {
  double px, rot_rad, trans_m;
};

void refine(const Chain& chain, const Noise& noise, Eigen::Isometry3d& x, Eigen::Isometry3d& z) {
  const auto n = chain.views.size();
  const int unknowns = 12 + 6 * static_cast<int>(n);
  const int rows = chain.residual_count + 6 * static_cast<int>(n);
  Eigen::VectorXd eps = Eigen::VectorXd::Zero(6 * static_cast<Eigen::Index>(n));
  const double prior[6] = {1 / noise.rot_rad, 1 / noise.rot_rad, 1 / noise.rot_rad,
                           1 / noise.trans_m, 1 / noise.trans_m, 1 / noise.trans_m};
  auto hand = [&](std::size_t i, const Eigen::VectorXd& e) {
    return moved(chain.views[i].base_T_hand, e.data() + 6 * i);
  };
  auto evaluate = [&](const Eigen::Isometry3d& xx, const Eigen::Isometry3d& zz,
                      const Eigen::VectorXd& e, Eigen::VectorXd& r) {
    r.resize(rows);
    const Eigen::Isometry3d cam_T_base = xx.inverse();
    for (std::size_t i = 0; i < n; ++i)
      chain.view_residuals(i, cam_T_base * hand(i, e) * zz, r.data() + chain.first[i]);
    r.head(chain.residual_count) /= noise.px;
    for (int k = 0; k < 6 * static_cast<int>(n); ++k)
      r[chain.residual_count + k] = e[k] * prior[k % 6];
  };
  Eigen::VectorXd r, rp, rm;
  evaluate(x, z, eps, r);
  double cost = r.squaredNorm();
  double mu = 1e-3;
  const double h = 1e-6;
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rows, unknowns);
  for (int it = 0; it < 100; ++it) {
    for (int k = 0; k < 12; ++k) {  // the two transforms move every view
      double d[12] = {};
      d[k] = h;
      const Eigen::Isometry3d xp = k < 6 ? moved(x, d) : x, zp = k < 6 ? z : moved(z, d + 6);
      d[k] = -h;
      const Eigen::Isometry3d xm = k < 6 ? moved(x, d) : x, zm = k < 6 ? z : moved(z, d + 6);
      evaluate(xp, zp, eps, rp);
      evaluate(xm, zm, eps, rm);
      J.col(k) = (rp - rm) / (2 * h);
    }
    const Eigen::Isometry3d cam_T_base = x.inverse();
    for (std::size_t i = 0; i < n; ++i) {  // a robot correction moves its own view only
      const int m = 2 * static_cast<int>(chain.object[i].size());
      Eigen::VectorXd a(m), b(m);
      for (int k = 0; k < 6; ++k) {
        Eigen::VectorXd e = eps;
        e[static_cast<Eigen::Index>(6 * i) + k] += h;
        chain.view_residuals(i, cam_T_base * hand(i, e) * z, a.data());
        e[static_cast<Eigen::Index>(6 * i) + k] -= 2 * h;
        chain.view_residuals(i, cam_T_base * hand(i, e) * z, b.data());
        const int col = 12 + 6 * static_cast<int>(i) + k;
        J.col(col).segment(chain.first[i], m) = (a - b) / (2 * h * noise.px);
        J(chain.residual_count + 6 * static_cast<int>(i) + k, col) = prior[k];
      }
    }
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool accepted = false;
    double new_cost = cost;
    Eigen::VectorXd step;
    while (!accepted && mu < 1e10) {
      Eigen::MatrixXd damped = A;
      damped.diagonal() += mu * A.diagonal();
      step = damped.ldlt().solve(-g);
      const Eigen::Isometry3d xn = moved(x, step.data()), zn = moved(z, step.data() + 6);
      const Eigen::VectorXd en = eps + step.tail(6 * static_cast<Eigen::Index>(n));
      evaluate(xn, zn, en, rp);
      new_cost = rp.squaredNorm();
      if (new_cost < cost) {
        x = xn;
        z = zn;
        eps = en;
        r = rp;
        accepted = true;
        mu = std::max(mu / 10, 1e-12);
      } else {
        mu *= 10;
      }
    }
    if (!accepted) return;  // no step lowers the cost: at the minimum
    const double gain = cost - new_cost;
    cost = new_cost;
    if (gain <= 1e-12 * cost || step.norm() < 1e-13) return;
  }
}

}  // namespace

void check_hand_eye_motion(const std::vector<Eigen::Isometry3d>& base_T_hand,
                           const HandEyeOptions& o) {
  const auto n = base_T_hand.size();
  const int needed = std::max(o.min_views, 3);  // the closed form needs three
  if (static_cast<int>(n) < needed)
    throw CalibError("hand-eye: " + std::to_string(n) + " usable poses, need at least " +
                     std::to_string(needed) + " (10 or more, rotated about varied axes)");
  // The rotations between every two poses, as rotation vectors in the hand frame.
  Eigen::MatrixXd w(static_cast<Eigen::Index>(n * (n - 1) / 2), 3);
  Eigen::Index k = 0;
  double largest = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      const Eigen::AngleAxisd a(base_T_hand[i].linear().transpose() * base_T_hand[j].linear());
      w.row(k++) = (a.angle() * a.axis()).transpose();
      largest = std::max(largest, a.angle() * vvs::kDegPerRad);
    }
  if (largest < o.min_rotation_deg)
    throw CalibError(
        "hand-eye: degenerate motion: the hand hardly rotates between poses "
        "(largest rotation " +
        std::to_string(largest) + " deg, need at least " + std::to_string(o.min_rotation_deg) +
        " deg); turn the board about at least two different axes");
  // All about one axis: the stacked rotation vectors are rank one; the second
  // singular value (as an RMS angle) says how far the set departs from that.
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(w, Eigen::ComputeThinV);
  const double second =
      svd.singularValues()[1] / std::sqrt(static_cast<double>(w.rows())) * vvs::kDegPerRad;
  if (second < o.min_second_axis_deg)
    throw CalibError(
        "hand-eye: degenerate motion: the rotations between poses are all about "
        "one axis (hand frame " +
        vector_text(svd.matrixV().col(0)) + "; spread about any other axis " +
        std::to_string(second) + " deg RMS, need at least " +
        std::to_string(o.min_second_axis_deg) +
        " deg): the camera's offset along that axis cannot be observed; tilt "
        "the board about a second axis too");
}

HandEyeResult calibrate_hand_eye(const Board& board, const camera::Intrinsics& left,
                                 const std::vector<HandEyeView>& views, const HandEyeOptions& o) {
  if (o.refine && !(o.robot_translation_mm > 0 && o.robot_rotation_deg > 0))
    throw CalibError("hand-eye: the robot accuracy must be positive (got " +
                     std::to_string(o.robot_translation_mm) + " mm, " +
                     std::to_string(o.robot_rotation_deg) + " deg)");
  std::vector<Eigen::Isometry3d> robot;
  for (const auto& v : views) robot.push_back(v.base_T_hand);
  check_hand_eye_motion(robot, o);
  Chain chain{views,
              {},
              (cv::Mat_<double>(3, 3) << left.fx, 0, left.cx, 0, left.fy, left.cy, 0, 0, 1),
              left.distortion.empty() ? cv::Mat::zeros(1, 5, CV_64F)
                                      : cv::Mat(left.distortion, true).reshape(1, 1),
              {}};
  HandEyeResult result;
  std::vector<Eigen::Isometry3d> cam_T_board;
  std::vector<cv::Mat> r_board_cam, t_board_cam, r_hand_base, t_hand_base;
  for (const auto& v : views) {
    if (v.detection.size() < 4)
      throw CalibError("hand-eye: view " + v.name + " has " + std::to_string(v.detection.size()) +
                       " corners, need at least 4");
    chain.object.push_back(board.corners(v.detection.ids));
    chain.first.push_back(chain.residual_count);
    chain.residual_count += 2 * static_cast<int>(v.detection.size());
    cv::Mat rvec, tvec;
    // IPPE: the exact planar solution (no local minimum to fall into), then LM.
    if (!cv::solvePnP(chain.object.back(), v.detection.image_points, chain.K, chain.D, rvec, tvec,
                      false, cv::SOLVEPNP_IPPE))
      throw CalibError("hand-eye: view " + v.name + ": no board pose (solvePnP failed)");
    cv::solvePnPRefineLM(chain.object.back(), v.detection.image_points, chain.K, chain.D, rvec,
                         tvec);
    std::vector<cv::Point2f> projected;
    cv::projectPoints(chain.object.back(), rvec, tvec, chain.K, chain.D, projected);
    double sum = 0;
    for (std::size_t j = 0; j < projected.size(); ++j)
      sum += std::pow(cv::norm(projected[j] - v.detection.image_points[j]), 2);
    HandEyeViewReport report;
    report.name = v.name;
    report.points = static_cast<int>(projected.size());
    report.pnp_rms_px = std::sqrt(sum / static_cast<double>(projected.size()));
    result.views.push_back(report);
    cam_T_board.push_back(from_cv(rvec, tvec));
    // Fresh matrices each time: cv::Mat shares its buffer, so reusing one would
    // overwrite what was pushed before.
    cv::Mat r1, t1, r2, t2;
    to_cv(cam_T_board.back().inverse(), r1, t1);
    to_cv(v.base_T_hand.inverse(), r2, t2);
    r_board_cam.push_back(r1);
    t_board_cam.push_back(t1);
    r_hand_base.push_back(r2);
    t_hand_base.push_back(t2);
  }
  // cTw·wTb = cTg·gTb with c = board, w = camL, g = hand, b = base (see the header).
  cv::Mat r_cam_base, t_cam_base, r_board_hand, t_board_hand;
  cv::calibrateRobotWorldHandEye(r_board_cam, t_board_cam, r_hand_base, t_hand_base, r_cam_base,
                                 t_cam_base, r_board_hand, t_board_hand,
                                 cv::CALIB_ROBOT_WORLD_HAND_EYE_SHAH);
  cv::Mat rv;
  cv::Rodrigues(r_cam_base, rv);
  Eigen::Isometry3d x = from_cv(rv, t_cam_base).inverse();  // base_T_camL
  cv::Rodrigues(r_board_hand, rv);
  Eigen::Isometry3d z = from_cv(rv, t_board_hand).inverse();  // hand_T_board
  if (!x.matrix().allFinite() || !z.matrix().allFinite())
    throw CalibError("hand-eye: the closed-form solution failed (non-finite result)");
  if (o.refine) {
    // The corners' noise from the views fitted alone (a floor keeps perfect
    // synthetic data from making the robot prior irrelevant).
    double sum = 0;
    for (const auto& v : result.views) sum += v.pnp_rms_px * v.pnp_rms_px;
    const double px = std::max(0.02, std::sqrt(sum / static_cast<double>(result.views.size())));
    refine(chain, {px, o.robot_rotation_deg / vvs::kDegPerRad, o.robot_translation_mm * 1e-3}, x,
           z);
  }
  Eigen::VectorXd r;
  chain.residuals(x, z, r);
  int k = 0;
  double t_sum = 0, r_sum = 0;
  for (std::size_t i = 0; i < views.size(); ++i) {
    auto& report = result.views[i];
    const int m = 2 * report.points;
    report.rms_px = std::sqrt(r.segment(k, m).squaredNorm() / report.points);
    k += m;
    const Eigen::Isometry3d gap = (views[i].base_T_hand * z).inverse() * (x * cam_T_board[i]);
    report.translation_mm = gap.translation().norm() * 1e3;
    report.rotation_deg = angle_deg(gap.linear());
    t_sum += report.translation_mm * report.translation_mm;
    r_sum += report.rotation_deg * report.rotation_deg;
  }
  const auto n = static_cast<double>(views.size());
  result.base_T_camL = x;
  result.hand_T_board = z;
  result.rms_px = std::sqrt(r.squaredNorm() / (chain.residual_count / 2));
  result.translation_rms_mm = std::sqrt(t_sum / n);
  result.rotation_rms_deg = std::sqrt(r_sum / n);
  return result;
}

}  // namespace vvs::calib
