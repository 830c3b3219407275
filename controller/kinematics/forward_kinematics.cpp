#include "controller/kinematics/forward_kinematics.hpp"

#include <cmath>

namespace vvs::kin {

namespace {

// cos and sin of a link twist; exact for multiples of 90 deg (every SRS twist),
// which saves two library calls per link and keeps zeros exactly zero.
void twist_cos_sin(double alpha, double& c, double& s) noexcept {
  const double quarter = alpha / (0.5 * M_PI);
  const double k = std::round(quarter);
  if (std::abs(quarter - k) < 1e-12) {
    static constexpr double kCos[4] = {1, 0, -1, 0}, kSin[4] = {0, 1, 0, -1};
    const int i = static_cast<int>(k) & 3;
    c = kCos[i];
    s = kSin[i];
    return;
  }
  c = std::cos(alpha);
  s = std::sin(alpha);
}

}  // namespace

Eigen::Isometry3d dh_transform(double theta, double d, double a, double alpha) noexcept {
  double st = 0, ct = 0;
  ::sincos(theta, &st, &ct);  // one call for both (glibc)
  double ca = 0, sa = 0;
  twist_cos_sin(alpha, ca, sa);
  Eigen::Isometry3d t;
  t.matrix() << ct, -st * ca, st * sa, a * ct,  //
      st, ct * ca, -ct * sa, a * st,            //
      0, sa, ca, d,                             //
      0, 0, 0, 1;
  return t;
}

void dh_frames(const RobotModel& m, const Joints& q, std::array<Eigen::Isometry3d, 8>& f) noexcept {
  f[0] = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < kJoints; ++i) {
    const double theta = m.direction[i] * q[static_cast<Eigen::Index>(i)];
    f[i + 1] = f[i] * dh_transform(theta, m.d_m[i], m.a_m[i], m.alpha_rad[i]);
  }
}

Eigen::Isometry3d fk_dh7(const RobotModel& m, const Joints& q) noexcept {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < kJoints; ++i) {
    t = t * dh_transform(m.direction[i] * q[static_cast<Eigen::Index>(i)], m.d_m[i], m.a_m[i],
                         m.alpha_rad[i]);
  }
  return t;
}

Eigen::Isometry3d fk_flange(const RobotModel& m, const Joints& q) noexcept {
  return fk_dh7(m, q) * m.dh7_T_flange;
}

Eigen::Isometry3d fk_tool(const RobotModel& m, const Joints& q) noexcept {
  return fk_dh7(m, q) * m.dh7_T_tool();
}

Jacobian jacobian_tool(const RobotModel& m, const Joints& q) noexcept {
  std::array<Eigen::Isometry3d, 8> f;
  dh_frames(m, q, f);
  const Eigen::Vector3d p = (f[7] * m.dh7_T_tool()).translation();
  Jacobian j;
  for (std::size_t i = 0; i < kJoints; ++i) {
    // Joint i+1 turns about z of frame i, in the direction the model says.
    const Eigen::Vector3d z = m.direction[i] * f[i].linear().col(2);
    const auto c = static_cast<Eigen::Index>(i);
    j.block<3, 1>(0, c) = z.cross(p - f[i].translation());
    j.block<3, 1>(3, c) = z;
  }
  return j;
}

double manipulability(const Jacobian& j) noexcept {
  const double det = (j * j.transpose()).determinant();
  return det > 0 ? std::sqrt(det) : 0.0;
}

}  // namespace vvs::kin
