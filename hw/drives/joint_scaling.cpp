#include "hw/drives/joint_scaling.hpp"

#include <stdexcept>
#include <string>

#include "common/config_reader.hpp"

namespace vvs::drives {

void JointScaling::validate_range(double min_rad, double max_rad, const char* what) const {
  constexpr double lim = std::numeric_limits<std::int32_t>::max();
  for (double a : {min_rad, max_rad}) {
    const double c = (a - offset_rad) * counts_per_rad();
    if (!(std::abs(c) < lim)) {
      throw std::invalid_argument(
          std::string(what) + ": joint limit " + std::to_string(a * 180 / std::numbers::pi) +
          " deg is outside the drive's 32-bit position range (" + std::to_string(c) +
          " counts); lower counts_per_rev or "
          "gear_ratio, or move offset_deg");
    }
  }
}

JointScaling read_joint_scaling(ConfigSection& s) {
  JointScaling j;
  j.counts_per_rev = s.number("counts_per_rev", 1, 1e9, j.counts_per_rev);
  j.gear_ratio = s.number("gear_ratio", 1e-3, 1e5, j.gear_ratio);
  const auto dir = s.integer("direction", -1, 1, 1);
  if (dir == 0) s.fail("direction", "expected 1 or -1, got 0");
  j.direction = static_cast<int>(dir);
  j.offset_rad = s.number("offset_deg", -360, 360, 0.0) * std::numbers::pi / 180;
  return j;
}

}  // namespace vvs::drives
