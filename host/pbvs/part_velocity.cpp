#include "host/pbvs/part_velocity.hpp"

#include <cmath>

#include "host/pbvs/pbvs_law.hpp"

namespace vvs::pbvs {

void PartVelocity::update(std::int64_t capture_ns, const Eigen::Isometry3d& left_T_part) {
  if (samples_ > 0 && capture_ns <= last_ns_) samples_ = 0;
  if (samples_ > 0) {
    const double dt = static_cast<double>(capture_ns - last_ns_) * 1e-9;
    const Eigen::Vector3d v = (left_T_part.translation() - last_.translation()) / dt;
    const Eigen::Vector3d w =
        rotation_vector(left_T_part.linear() * last_.linear().transpose()) / dt;
    // The first difference is taken whole; later ones are blended by how much
    // time they cover against tau (frames at irregular intervals weigh fairly).
    const double a = samples_ == 1 ? 1.0 : 1.0 - std::exp(-dt / tau_s_);
    v_ += a * (v - v_);
    w_ += a * (w - w_);
  }
  last_ns_ = capture_ns;
  last_ = left_T_part;
  ++samples_;
}

Eigen::Isometry3d PartVelocity::motion(double dt_s) const {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  if (!valid()) return m;
  const Eigen::Vector3d rv = w_ * dt_s;
  if (rv.norm() > 0) m.linear() = Eigen::AngleAxisd(rv.norm(), rv.normalized()).toRotationMatrix();
  // p' = R (p - c) + c + v dt, c the part's origin.
  const Eigen::Vector3d c = last_.translation();
  m.translation() = c + v_ * dt_s - m.linear() * c;
  return m;
}

}  // namespace vvs::pbvs
