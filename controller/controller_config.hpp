#pragma once
// servo-controller's configuration, read strictly from YAML (see
// bringup/config/servo-controller.yaml for every key with its range).
// SI units inside; the file speaks mm, degrees and ms. Set-up only.

#include <filesystem>
#include <string>

#include "proto/link_config.hpp"

namespace vvs::controller {

struct CommandLimits {
  double max_step_m = 0.020;         // largest displacement one packet may ask for
  double max_step_rad = 0.087;       // largest rotation one packet may ask for
  double min_image_cycle_s = 0.001;  // T outside [min, max] is refused
  double max_image_cycle_s = 0.200;
  // |controller wall clock - send time| above this refuses the command: bounds what
  // a replay can do after a receiver restart, and catches unsynchronised clocks.
  double max_command_age_s = 1.0;
};

struct ControllerConfig {
  proto::LinkConfig link;
  double period_s = 0.001;  // control cycle Δt
  CommandLimits limits;
  double telemetry_rate_hz = 50.0;
  std::string log_level = "info";
};

// Throws vvs::ConfigError naming the file, key and allowed range.
ControllerConfig load_controller_config(const std::filesystem::path& file);

}  // namespace vvs::controller
