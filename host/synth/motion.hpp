#pragma once
// Scripted motions of a part for the synthetic sequences, in the left camera's
// frame (pure functions of time; no I/O).
//   static       the base pose throughout
//   table2       the paper's Table II motion: (-125, -152, -66) mm and a
//                rotation vector of (-44, 43, 54) deg about the part's origin,
//                with a minimum-jerk profile over 14 s (mean speeds as the
//                paper's (-8.9, -10.9, -4.7) mm/s)
//   table2-fast  the same path in a quarter of the time (3.5 s)
//   leave-view   +x out of the image and back (0.35 m at mid-time), 3 s
//   approach     20 mm nearer the camera and 15 mm sideways, 2 s
#include <string>
#include <string_view>

#include <Eigen/Geometry>

namespace vvs::synth {

// Throws std::invalid_argument listing the presets for an unknown name.
double motion_duration(std::string_view preset);
Eigen::Isometry3d motion_pose(std::string_view preset, double t, const Eigen::Isometry3d& base);

}  // namespace vvs::synth
