#include "host/server/servo_gate.hpp"

#include <algorithm>

namespace vvs::server {

const char* to_string(HoldReason reason) {
  switch (reason) {
    case HoldReason::none:
      return "none";
    case HoldReason::lost_m:
      return "ObjectM lost";
    case HoldReason::lost_f:
      return "ObjectF lost";
    case HoldReason::uncertain_m:
      return "ObjectM uncertain";
    case HoldReason::uncertain_f:
      return "ObjectF uncertain";
    case HoldReason::not_finite:
      return "displacement not finite";
    case HoldReason::camera_lost:
      return "camera lost";
    case HoldReason::starting:
      return "starting";
    case HoldReason::hand_disagrees:
      return "ObjectM disagrees with the hand";
    case HoldReason::cycle_too_long:
      return "image cycle too long";
  }
  return "?";
}

namespace {
bool uncertain(const estimate::PartEstimate& e, const GateLimits& limits) {
  if (!e.covariance.allFinite()) return true;
  return e.position_std() > limits.max_position_std_m ||
         e.rotation_std() > limits.max_rotation_std_rad;
}
}  // namespace

HoldReason gate(const estimate::PartEstimate& m, const estimate::PartEstimate& f,
                const GateLimits& limits) {
  if (!m.tracked || !m.camera_T_part.matrix().allFinite()) return HoldReason::lost_m;
  if (!f.tracked || !f.camera_T_part.matrix().allFinite()) return HoldReason::lost_f;
  if (uncertain(m, limits)) return HoldReason::uncertain_m;
  if (uncertain(f, limits)) return HoldReason::uncertain_f;
  return HoldReason::none;
}

HoldReason cycle_gate(double& cycle_s, const CycleLimits& limits) {
  if (!(cycle_s <= limits.max_s)) return HoldReason::cycle_too_long;  // NaN included
  cycle_s = std::max(cycle_s, limits.min_s);
  return HoldReason::none;
}

double limit_step(Eigen::Vector3d& dp, Eigen::Vector3d& dw, double max_m, double max_rad) {
  const double p = dp.norm(), w = dw.norm();
  double s = 1.0;
  if (p > max_m) s = std::min(s, max_m / p);
  if (w > max_rad) s = std::min(s, max_rad / w);
  dp *= s;
  dw *= s;
  return s;
}

bool settled(const Eigen::Matrix<double, 6, 1>& error, double tol_m, double tol_rad) {
  return error.head<3>().norm() <= tol_m && error.tail<3>().norm() <= tol_rad;
}

}  // namespace vvs::server
