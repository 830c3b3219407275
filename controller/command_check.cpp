#include "controller/command_check.hpp"

#include <cmath>
#include <cstdio>

namespace vvs::controller {
namespace {

bool finite(const vvs::v1::Vector3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

double norm(const vvs::v1::Vector3& v) {
  return std::sqrt(v.x() * v.x() + v.y() * v.y() + v.z() * v.z());
}

CommandCheck refuse(vvs::v1::FaultCode code, const char* format, double value, double limit) {
  char text[200];
  std::snprintf(text, sizeof text, format, value, limit);
  return {code, text};
}

}  // namespace

CommandCheck check_command(const vvs::v1::ServoCommand& c, const CommandLimits& limits,
                           std::int64_t now_ns, std::int64_t started_ns) {
  using vvs::v1::FAULT_CODE_INVALID_COMMAND;
  using vvs::v1::FAULT_CODE_STEP_LIMIT;
  if (c.mode() != vvs::v1::COMMAND_MODE_SERVO && c.mode() != vvs::v1::COMMAND_MODE_HOLD &&
      c.mode() != vvs::v1::COMMAND_MODE_STOP && c.mode() != vvs::v1::COMMAND_MODE_ENABLE) {
    return {FAULT_CODE_INVALID_COMMAND,
            "mode " + std::to_string(c.mode()) + " is not servo, hold, stop or enable"};
  }
  if (!finite(c.delta_position_m()) || !finite(c.delta_rotation_rad()) ||
      !std::isfinite(c.image_cycle_s())) {
    return {FAULT_CODE_INVALID_COMMAND, "displacement or image cycle is NaN or infinite"};
  }
  if (c.send_time_ns() < started_ns) {
    char text[160];
    std::snprintf(text, sizeof text,
                  "command sent %.3f s before this controller started (a replay?)",
                  (static_cast<double>(started_ns) - static_cast<double>(c.send_time_ns())) * 1e-9);
    return {vvs::v1::FAULT_CODE_STALE_COMMAND, text};
  }
  // In double: the difference of two arbitrary int64 values can overflow.
  if (const double age =
          (static_cast<double>(now_ns) - static_cast<double>(c.send_time_ns())) * 1e-9;
      std::abs(age) > limits.max_command_age_s) {
    return refuse(vvs::v1::FAULT_CODE_STALE_COMMAND,
                  "command sent %.3f s from the controller's clock, limit %.3f s (replayed, or "
                  "clocks not synchronised?)",
                  age, limits.max_command_age_s);
  }
  if (c.mode() != vvs::v1::COMMAND_MODE_SERVO) return {};
  if (c.image_cycle_s() < limits.min_image_cycle_s ||
      c.image_cycle_s() > limits.max_image_cycle_s) {
    char text[160];
    std::snprintf(text, sizeof text, "image cycle %.3f ms outside [%.3f, %.3f] ms",
                  c.image_cycle_s() * 1e3, limits.min_image_cycle_s * 1e3,
                  limits.max_image_cycle_s * 1e3);
    return {FAULT_CODE_INVALID_COMMAND, text};
  }
  if (const double d = norm(c.delta_position_m()); d > limits.max_step_m) {
    return refuse(FAULT_CODE_STEP_LIMIT, "displacement %.3f mm above the %.3f mm per-packet limit",
                  d * 1e3, limits.max_step_m * 1e3);
  }
  if (const double a = norm(c.delta_rotation_rad()); a > limits.max_step_rad) {
    return refuse(FAULT_CODE_STEP_LIMIT, "rotation %.3f deg above the %.3f deg per-packet limit",
                  a * 180.0 / M_PI, limits.max_step_rad * 180.0 / M_PI);
  }
  return {};
}

}  // namespace vvs::controller
