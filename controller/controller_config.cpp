#include "controller/controller_config.hpp"

#include <numbers>

#include "common/config_reader.hpp"

namespace vvs::controller {

ControllerConfig load_controller_config(const std::filesystem::path& file) {
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  ControllerConfig c;
  c.link = proto::read_link_config(root.section("link"));

  auto control = root.section("control");
  c.period_s = control.number("period_ms", 0.125, 10.0) * 1e-3;
  c.limits.max_step_m = control.number("max_step_mm", 0.01, 100.0) * 1e-3;
  c.limits.max_step_rad = control.number("max_step_deg", 0.01, 30.0) * std::numbers::pi / 180.0;
  c.limits.min_image_cycle_s = control.number("min_image_cycle_ms", 0.1, 1000.0, 1.0) * 1e-3;
  c.limits.max_image_cycle_s = control.number("max_image_cycle_ms", 1.0, 5000.0, 200.0) * 1e-3;
  c.limits.max_command_age_s = control.number("max_command_age_ms", 1.0, 60'000.0, 1000.0) * 1e-3;
  if (c.limits.min_image_cycle_s >= c.limits.max_image_cycle_s) {
    control.fail("min_image_cycle_ms", "must be below control.max_image_cycle_ms");
  }

  c.telemetry_rate_hz = root.section("telemetry").number("rate_hz", 1.0, 1000.0);
  c.log_level = root.choice("log_level", {"trace", "debug", "info", "warn", "error"}, "info");
  doc.finish();
  return c;
}

}  // namespace vvs::controller
