#pragma once
// Joint angle <-> drive position units (encoder counts), the same for CiA 402
// and Modbus drives:
//   counts = direction · (angle - offset) · gear_ratio · counts_per_rev / 2π
// Pure and real-time safe; read_joint_scaling() validates (not real-time).

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

namespace vvs {
class ConfigSection;
}

namespace vvs::drives {

struct JointScaling {
  double counts_per_rev = 1 << 20;  // motor encoder counts per motor revolution
  double gear_ratio = 100.0;        // motor revolutions per joint revolution
  int direction = 1;                // +1 or -1: drive's positive sense against the joint's
  double offset_rad = 0.0;          // joint angle at drive position 0

  double counts_per_rad() const noexcept {
    return direction * gear_ratio * counts_per_rev / (2 * std::numbers::pi);
  }
  // Saturates at the int32 range; validate() makes sure the joint's range fits.
  std::int32_t to_counts(double rad) const noexcept {
    const double c = std::round((rad - offset_rad) * counts_per_rad());
    constexpr double lo = std::numeric_limits<std::int32_t>::min();
    constexpr double hi = std::numeric_limits<std::int32_t>::max();
    if (!(c >= lo)) return std::numeric_limits<std::int32_t>::min();  // also NaN
    if (c > hi) return std::numeric_limits<std::int32_t>::max();
    return static_cast<std::int32_t>(c);
  }
  double to_rad(std::int32_t counts) const noexcept {
    return offset_rad + static_cast<double>(counts) / counts_per_rad();
  }
  // Throws std::invalid_argument naming `what` if [min_rad, max_rad] leaves the
  // int32 position range of the drive.
  void validate_range(double min_rad, double max_rad, const char* what) const;
};

// Reads counts_per_rev, gear_ratio, direction, offset_deg (all optional, the
// defaults above) from one section of a strict config file.
JointScaling read_joint_scaling(ConfigSection& s);

}  // namespace vvs::drives
