#include "host/server/servo_gate.hpp"

#include <algorithm>

namespace vvs::server {

const char* to_string(HoldReason reason) {
  switch (reason) {
    case HoldReason::kNone:
      return "none";
    case HoldReason::kLostM:
      return "ObjectM lost";
    case HoldReason::kLostF:
      return "ObjectF lost";
    case HoldReason::kUncertainM:
      return "ObjectM uncertain";
    case HoldReason::kUncertainF:
      return "ObjectF uncertain";
    case HoldReason::kNotFinite:
      return "displacement not finite";
    case HoldReason::kCameraLost:
      return "camera lost";
    case HoldReason::kStarting:
      return "starting";
    case HoldReason::kHandDisagrees:
      return "ObjectM disagrees with the hand";
    case HoldReason::kCycleTooLong:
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
  if (!m.tracked || !m.camera_T_part.matrix().allFinite()) return HoldReason::kLostM;
  if (!f.tracked || !f.camera_T_part.matrix().allFinite()) return HoldReason::kLostF;
  if (uncertain(m, limits)) return HoldReason::kUncertainM;
  if (uncertain(f, limits)) return HoldReason::kUncertainF;
  return HoldReason::kNone;
}

HoldReason cycle_gate(double& cycle_s, const CycleLimits& limits) {
  if (!(cycle_s <= limits.max_s)) return HoldReason::kCycleTooLong;  // NaN included
  cycle_s = std::max(cycle_s, limits.min_s);
  return HoldReason::kNone;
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
