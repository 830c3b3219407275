#include "host/calib/synthetic_views.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include "common/units.hpp"
#include "host/calib/board_renderer.hpp"
#include "host/calib/calib_error.hpp"

namespace vvs::calib {
namespace {

// Uniform in [-1, 1) from the engine's raw output (portable across libraries).
struct Uniform {
  std::mt19937_64 engine;
  explicit Uniform(std::uint64_t seed) : engine(seed) {}
  double operator()() { return static_cast<double>(engine() >> 11) * 0x1.0p-52 - 1.0; }
  // Three draws in a fixed order (function arguments have none).
  Eigen::Vector3d scaled(double a, double b, double c) {
    const double x = a * (*this)();
    const double y = b * (*this)();
    const double z = c * (*this)();
    return {x, y, z};
  }
};

Eigen::Vector3d board_centre(const Board& b) {
  const cv::Point2d c = (b.area_min() + b.area_max()) * 0.5;
  return {c.x, c.y, 0};
}

// In-plane turn, then tilts about the board's x and y axes.
Eigen::Matrix3d tilt(const Eigen::Vector3d& angles) {
  const double in_plane = angles.x(), about_x = angles.y(), about_y = angles.z();
  return (Eigen::AngleAxisd(in_plane, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(about_x, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(about_y, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

// The board seen at no more than `max_deg` off its normal from `camera_centre`.
bool faces(const Eigen::Isometry3d& frame_T_board, const Board& b,
           const Eigen::Vector3d& camera_centre, double max_deg) {
  const Eigen::Vector3d to_board = (frame_T_board * board_centre(b) - camera_centre).normalized();
  return to_board.dot(frame_T_board.linear().col(2)) > std::cos(max_deg * vvs::kRadPerDeg);
}

}  // namespace

std::vector<Eigen::Isometry3d> stereo_board_poses(const Board& board,
                                                  const camera::StereoCalibration& rig, int count,
                                                  std::uint64_t seed) {
  // Where the optical axes pass closest (the rig's working point), in Σ_L.
  const Eigen::Vector3d c_l = Eigen::Vector3d::Zero(), z_l = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d c_r = rig.left_T_right.translation();
  const Eigen::Vector3d z_r = rig.left_T_right.linear().col(2);
  const Eigen::Vector3d w0 = c_l - c_r;
  const double b = z_l.dot(z_r), d = z_l.dot(w0), e = z_r.dot(w0);
  const double den = 1 - b * b;
  Eigen::Vector3d fix = Eigen::Vector3d(0, 0, 0.5);  // parallel axes: half a metre ahead
  if (den > 1e-6) {
    const double s = (b * e - d) / den, u = (e - b * d) / den;
    fix = 0.5 * ((c_l + s * z_l) + (c_r + u * z_r));
  }
  // The board faces the rig's midpoint, its x axis as close to the left camera's as can be.
  Eigen::Matrix3d facing;
  facing.col(2) = (fix - 0.5 * (c_l + c_r)).normalized();
  facing.col(0) =
      (Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(facing.col(2)) * facing.col(2))
          .normalized();
  facing.col(1) = facing.col(2).cross(facing.col(0));
  Uniform u(seed);
  std::vector<Eigen::Isometry3d> poses;
  for (int tries = 0; static_cast<int>(poses.size()) < count; ++tries) {
    if (tries > 20000)
      throw CalibError("synthetic views: cannot place the board " + board.spec +
                       " in both cameras' view; use a smaller board");
    const Eigen::Vector3d offset = u.scaled(0.06, 0.045, 0.08);
    Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
    // Strong tilts pin down the focal length and principal point (with tilts
    // of 35 instead of 45 degrees, the stereo rotation came out about twice as
    // far off in tests/host/calib).
    x.linear() =
        facing * tilt(u.scaled(25 * vvs::kRadPerDeg, 45 * vvs::kRadPerDeg, 45 * vvs::kRadPerDeg));
    x.translation() = fix + facing * offset - x.linear() * board_centre(board);
    const Eigen::Isometry3d right_T_board = rig.right_T_left * x;
    if (!faces(x, board, c_l, 60) || !faces(x, board, c_r, 60)) continue;
    if (!board_in_view(board, rig.left, x, 8) || !board_in_view(board, rig.right, right_T_board, 8))
      continue;
    poses.push_back(x);
  }
  return poses;
}

HandEyeScene hand_eye_scene(const Board& board, const camera::Intrinsics& left, int count,
                            std::uint64_t seed, bool one_axis) {
  HandEyeScene s;
  // The camera stands beside and above the arm, looking down at the work area,
  // image "up" roughly along the base's +z.
  const Eigen::Vector3d position(1.1, 0.1, 0.9), target(0.55, 0.05, 0.25);
  Eigen::Matrix3d r;
  r.col(2) = (target - position).normalized();
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  r.col(1) = -(up - up.dot(r.col(2)) * r.col(2)).normalized();
  r.col(0) = r.col(1).cross(r.col(2));
  s.base_T_camL.linear() = r;
  s.base_T_camL.translation() = position;
  // The board on the flange, its printed side away from it, offset and turned.
  s.hand_T_board.linear() = (Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  s.hand_T_board.translation() = Eigen::Vector3d(0.03, -0.02, 0.06);
  const Eigen::Isometry3d board_T_hand = s.hand_T_board.inverse();
  const Eigen::Isometry3d cam_T_base = s.base_T_camL.inverse();
  Uniform u(seed);
  for (int tries = 0; static_cast<int>(s.base_T_hand.size()) < count; ++tries) {
    if (tries > 20000)
      throw CalibError("synthetic hand-eye scene: cannot place the board " + board.spec +
                       " in the camera's view");
    Eigen::Isometry3d cam_T_board = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d base_T_hand;
    if (one_axis && !s.base_T_hand.empty()) {
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      step.linear() = Eigen::AngleAxisd(35 * vvs::kRadPerDeg * u(), Eigen::Vector3d::UnitZ())
                          .toRotationMatrix();
      step.translation() = u.scaled(0.04, 0.04, 0.04);
      base_T_hand = s.base_T_hand.front() * step;
      cam_T_board = cam_T_base * base_T_hand * s.hand_T_board;
    } else {
      cam_T_board.linear() =
          tilt(u.scaled(40 * vvs::kRadPerDeg, 30 * vvs::kRadPerDeg, 30 * vvs::kRadPerDeg));
      cam_T_board.translation() = Eigen::Vector3d(0, 0, 0.5) + u.scaled(0.04, 0.03, 0.08) -
                                  cam_T_board.linear() * board_centre(board);
      base_T_hand = s.base_T_camL * cam_T_board * board_T_hand;
    }
    if (!faces(cam_T_board, board, Eigen::Vector3d::Zero(), 55) ||
        !board_in_view(board, left, cam_T_board, 8))
      continue;
    s.base_T_hand.push_back(base_T_hand);
    s.camL_T_board.push_back(cam_T_board);
  }
  return s;
}

}  // namespace vvs::calib
