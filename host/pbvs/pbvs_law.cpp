#include "host/pbvs/pbvs_law.hpp"

#include <algorithm>
#include <cmath>

namespace vvs::pbvs {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// ObjectM's displacement d = (Δp_M, Δo) in Σ_L as the hand's in Σ: the hand
// moves so that the object's origin, T away from the hand's, makes the
// translation while the body turns: Δp_H = Δp_M + S(T) Δo.
void to_hand(const PbvsParameters& k, const Eigen::Matrix<double, 6, 1>& d,
             const Eigen::Vector3d& hand_to_m_left, PbvsOutput& out) {
  const Eigen::Matrix3d left_to_base = k.base_to_left.transpose();
  out.dp = left_to_base * (d.head<3>() + skew(hand_to_m_left) * d.tail<3>());
  out.dw = left_to_base * d.tail<3>();
}

}  // namespace

Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

Eigen::Vector3d rpy(const Eigen::Matrix3d& r) {
  // R = Rz(c) Ry(b) Rx(a): the common robotics convention.
  const double b = std::atan2(-r(2, 0), std::hypot(r(0, 0), r(1, 0)));
  const double a = std::atan2(r(2, 1), r(2, 2));
  const double c = std::atan2(r(1, 0), r(0, 0));
  return {a, b, c};
}

Eigen::Matrix3d from_rpy(const Eigen::Vector3d& v) {
  return (Eigen::AngleAxisd(v.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(v.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(v.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

double effective_gain(const PbvsParameters& k, const Eigen::Matrix<double, 6, 1>& e) {
  if (!(k.fine_gain > 0)) return k.gain;
  const double r = std::max(e.head<3>().norm() / k.fine_m, e.tail<3>().norm() / k.fine_rad);
  return k.fine_gain + (k.gain - k.fine_gain) * std::min(1.0, r);
}

PbvsOutput pbvs_step(const PbvsParameters& k, const PbvsInput& in) {
  PbvsOutput out;
  if (k.orientation == OrientationError::so3) {
    const Eigen::Isometry3d goal = in.left_T_f * in.f_T_goal;
    out.error.head<3>() = in.left_T_m.translation() - goal.translation();
    out.error.tail<3>() = rotation_vector(in.left_T_m.linear() * goal.linear().transpose());
  } else {
    // s* = s_F + (p_r, o_r): positions and angle triples added as vectors.
    out.error.head<3>() =
        in.left_T_m.translation() - (in.left_T_f.translation() + in.f_T_goal.translation());
    out.error.tail<3>() =
        rpy(in.left_T_m.linear()) - (rpy(in.left_T_f.linear()) + rpy(in.f_T_goal.linear()));
  }
  to_hand(k, -effective_gain(k, out.error) * out.error, in.hand_to_m_left, out);
  return out;
}

PbvsOutput goal_feed_forward(const PbvsParameters& k, const PbvsInput& in,
                             const Eigen::Isometry3d& goal_motion) {
  const Eigen::Isometry3d goal = in.left_T_f * in.f_T_goal;
  Eigen::Matrix<double, 6, 1> d;
  d.head<3>() = goal_motion * goal.translation() - goal.translation();
  d.tail<3>() = rotation_vector(goal_motion.linear());
  PbvsOutput out;
  to_hand(k, d, in.hand_to_m_left, out);
  return out;
}

}  // namespace vvs::pbvs
