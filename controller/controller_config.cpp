#include "controller/controller_config.hpp"

#include <numbers>

#include "common/config_reader.hpp"
#include "common/units.hpp"

namespace vvs::controller {
namespace {}

ControllerConfig load_controller_config(const std::filesystem::path& file) {
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  ControllerConfig c;
  c.link = proto::read_link_config(root.section("link"));

  c.robot_file = root.path("robot");
  try {
    c.robot = kin::load_robot(c.robot_file);
  } catch (const std::exception& e) {
    root.fail("robot", e.what());
  }

  auto control = root.section("control");
  // Commands stay this far inside the robot file's joint limits: a stop that
  // ends at a limit leaves the drive room to settle (a simulated one overshot
  // q6's limit by 0.02 deg), as a robot's soft limits sit inside its hard ones.
  const double margin = control.number("joint_limit_margin_deg", 0.0, 10.0, 1.0) * vvs::kRadPerDeg;
  for (auto& l : c.robot.limits) {
    if (l.max_rad - l.min_rad <= 2 * margin)
      control.fail("joint_limit_margin_deg",
                   "leaves a joint of " + c.robot_file.string() + " no range to move in");
    l.min_rad += margin;
    l.max_rad -= margin;
  }
  c.core.otg.period_s = control.number("period_ms", 0.125, 10.0) * 1e-3;
  c.limits.max_step_m = control.number("max_step_mm", 0.01, 100.0) * 1e-3;
  c.limits.max_step_rad = control.number("max_step_deg", 0.01, 30.0) * vvs::kRadPerDeg;
  c.limits.min_image_cycle_s = control.number("min_image_cycle_ms", 0.1, 1000.0, 1.0) * 1e-3;
  c.limits.max_image_cycle_s = control.number("max_image_cycle_ms", 1.0, 5000.0, 200.0) * 1e-3;
  if (c.limits.min_image_cycle_s >= c.limits.max_image_cycle_s) {
    control.fail("min_image_cycle_ms", "must be below control.max_image_cycle_ms");
  }
  c.limits.max_command_age_s = control.number("max_command_age_ms", 1.0, 60'000.0, 1000.0) * 1e-3;
  c.core.max_step_m = c.limits.max_step_m;
  c.core.max_step_rad = c.limits.max_step_rad;
  c.core.watchdog_cycles = control.number("watchdog_cycles", 1.0, 100.0, 3.0);
  c.core.joint_deceleration_rad_s2 =
      control.number("joint_deceleration_deg_s2", 1.0, 100'000.0, 300.0) * vvs::kRadPerDeg;
  if (auto w = control.optional_section("workspace")) {
    const auto lo = w->numbers<3>("min_mm", -10'000, 10'000);
    const auto hi = w->numbers<3>("max_mm", -10'000, 10'000);
    for (int i = 0; i < 3; ++i) {
      if (lo[static_cast<std::size_t>(i)] >= hi[static_cast<std::size_t>(i)]) {
        w->fail("min_mm", "must be below max_mm on every axis");
      }
    }
    c.core.workspace = Eigen::AlignedBox3d(Eigen::Vector3d(lo[0], lo[1], lo[2]) * 1e-3,
                                           Eigen::Vector3d(hi[0], hi[1], hi[2]) * 1e-3);
  }

  // The generator's limits, with the same defaults whether or not the file has an
  // otg: section (both modes and every stop keep them).
  auto& l = c.core.otg.limits;
  l = {0.250, 5.0, 50.0, 60 * vvs::kRadPerDeg, 450 * vvs::kRadPerDeg, 11'000 * vvs::kRadPerDeg};
  if (auto otg = root.optional_section("otg")) {
    c.core.otg.mode = otg->choice("mode", {"paper", "project"}, "paper") == "paper"
                          ? otg::OtgMode::paper
                          : otg::OtgMode::project;
    l.max_velocity_m_s = otg->number("max_velocity_mm_s", 1, 5000, 250) * 1e-3;
    l.max_acceleration_m_s2 = otg->number("max_acceleration_mm_s2", 1, 100'000, 5000) * 1e-3;
    l.max_jerk_m_s3 = otg->number("max_jerk_mm_s3", 1, 10'000'000, 50'000) * 1e-3;
    l.max_angular_velocity_rad_s =
        otg->number("max_angular_velocity_deg_s", 1, 1000, 60) * vvs::kRadPerDeg;
    l.max_angular_acceleration_rad_s2 =
        otg->number("max_angular_acceleration_deg_s2", 1, 100'000, 450) * vvs::kRadPerDeg;
    l.max_angular_jerk_rad_s3 =
        otg->number("max_angular_jerk_deg_s3", 1, 10'000'000, 11'000) * vvs::kRadPerDeg;
  }
  c.core.max_image_cycle_s = c.limits.max_image_cycle_s;
  // Joints accelerating past 3000 deg/s² mean a singularity or a joint limit: the
  // generator plans within a share of it, and the tick stops the arm beyond it.
  c.core.max_joint_acceleration_rad_s2 =
      control.number("max_joint_acceleration_deg_s2", 0.0, 100'000.0, 3000.0) * vvs::kRadPerDeg;

  if (auto r = root.optional_section("realtime")) {
    c.realtime.priority = static_cast<int>(r->integer("priority", 0, 99, 80));
    c.realtime.cpu = static_cast<int>(r->integer("cpu", -1, 1023, -1));
    c.realtime.lock_memory = r->boolean("lock_memory", true);
  }
  if (auto d = root.optional_section("dry_run")) {
    const auto deg = d->numbers<7>("start_joints_deg", -180, 180);
    for (int i = 0; i < kin::kJoints; ++i)
      c.dry_run.start_rad[i] = deg[static_cast<std::size_t>(i)] * vvs::kRadPerDeg;
    if (!c.robot.within_limits(c.dry_run.start_rad)) {
      d->fail("start_joints_deg", "outside the joint limits of " + c.robot_file.string());
    }
    c.dry_run.lag_s = d->number("lag_ms", 0.0, 1000.0, 5.0) * 1e-3;
  }

  if (auto d = root.optional_section("drives"))
    c.drives = read_drives_config(*d, c.robot, c.core.otg.period_s);

  // At least 10 Hz: vision-server takes 0.5 s without telemetry for a dead controller.
  c.telemetry_rate_hz = root.section("telemetry").number("rate_hz", 10.0, 1000.0);
  c.log_level = root.choice("log_level", {"trace", "debug", "info", "warn", "error"}, "info");
  doc.finish();
  return c;
}

}  // namespace vvs::controller
