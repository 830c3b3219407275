#pragma once
// Angle units, one name per direction: degrees in configs, logs and reports,
// radians in every computation. x_deg * kRadPerDeg is radians; x_rad *
// kDegPerRad is degrees.
#include <numbers>

namespace vvs {

inline constexpr double kRadPerDeg = std::numbers::pi / 180;
inline constexpr double kDegPerRad = 180 / std::numbers::pi;

}  // namespace vvs
