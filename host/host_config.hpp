#pragma once
// vision-server's configuration, read strictly from YAML (see
// bringup/config/vision-server.yaml for every key with its range). Set-up only.

#include <array>
#include <filesystem>
#include <optional>
#include <string>

#include "proto/link_config.hpp"

namespace vvs::host {

// A scripted command stream that stands in for the camera pipeline until it exists
// (and stays as a link check for bring-up): constant steps at a jittered cycle.
struct TestStreamConfig {
  int commands = 100;
  double cycle_s = 0.010;
  double jitter = 0.5;  // fraction of the cycle, uniform in ±jitter·cycle
  std::array<double, 3> step_m{0.0001, -0.00005, 0.00002};
  std::array<double, 3> step_rad{0.0, 0.0, 0.0001};
  double ack_timeout_s = 2.0;
};

struct HostConfig {
  proto::LinkConfig link;
  std::optional<TestStreamConfig> test_stream;
  std::string log_level = "info";
};

// Throws vvs::ConfigError naming the file, key and allowed range.
HostConfig load_host_config(const std::filesystem::path& file);

}  // namespace vvs::host
