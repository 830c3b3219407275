#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "common/config_reader.hpp"
#include "controller/controller_config.hpp"
#include "support/link_fixtures.hpp"
#include "support/temp_dir.hpp"

namespace {

const std::string kGood = std::string(R"(
link: {bind_port: 47001, peer_port: 47002, key_file: link.key}
robot: )") + VVS_SOURCE_DIR +
                          R"(/hw/models/robots/iiwa14.yaml
control: {period_ms: 1.0, max_step_mm: 20, max_step_deg: 5}
telemetry: {rate_hz: 50}
)";

std::string error_for(const std::string& yaml) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path());
  try {
    vvs::controller::load_controller_config(dir.write("servo.yaml", yaml));
  } catch (const vvs::ConfigError& e) {
    std::string s = e.what();
    return s.substr(s.find("servo.yaml"));
  }
  return "";
}

TEST(ControllerConfig, LoadsInSIUnits) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path());
  const auto c = vvs::controller::load_controller_config(dir.write("servo.yaml", kGood));
  EXPECT_DOUBLE_EQ(c.core.otg.period_s, 0.001);
  EXPECT_EQ(c.robot.name, "kuka-lbr-iiwa-14-r820");
  EXPECT_EQ(c.core.otg.mode, vvs::otg::OtgMode::paper);
  EXPECT_DOUBLE_EQ(c.limits.max_step_m, 0.020);
  EXPECT_NEAR(c.limits.max_step_rad, 5 * M_PI / 180, 1e-12);
  EXPECT_DOUBLE_EQ(c.telemetry_rate_hz, 50);
  EXPECT_EQ(c.link.key_file, dir.path() / "link.key");
  EXPECT_DOUBLE_EQ(c.limits.max_command_age_s, 1.0);
  EXPECT_EQ(c.log_level, "info");
}

TEST(ControllerConfig, ErrorsNameKeyAndRange) {
  EXPECT_EQ(error_for(std::string(kGood) + "bogus: 1\n"), "servo.yaml: bogus: unknown key");
  std::string bad = kGood;
  bad.replace(bad.find("period_ms: 1.0"), 14, "period_ms: 50");
  EXPECT_EQ(error_for(bad),
            "servo.yaml: control.period_ms: expected a number in [0.125, 10], got 50");
  // Telemetry below 10 Hz would read as a dead controller to vision-server (0.5 s).
  std::string slow = kGood;
  slow.replace(slow.find("rate_hz: 50"), 11, "rate_hz: 5");
  EXPECT_EQ(error_for(slow),
            "servo.yaml: telemetry.rate_hz: expected a number in [10, 1000], got 5");
  EXPECT_EQ(error_for(std::string(kGood) + "log_level: loud\n"),
            "servo.yaml: log_level: expected one of {trace, debug, info, warn, error}, got 'loud'");
  std::string inverted = kGood;
  inverted.replace(inverted.find("max_step_deg: 5"), 15,
                   "max_step_deg: 5, min_image_cycle_ms: 100, max_image_cycle_ms: 50");
  EXPECT_EQ(error_for(inverted),
            "servo.yaml: control.min_image_cycle_ms: must be below control.max_image_cycle_ms");
}

TEST(ControllerConfig, RobotAndDryRunAreChecked) {
  std::string bad = kGood;
  bad.replace(bad.find("iiwa14.yaml"), 11, "nothere.yaml");
  EXPECT_NE(error_for(bad).find("servo.yaml: robot: "), std::string::npos);
  EXPECT_NE(error_for(kGood + "dry_run: {start_joints_deg: [0, 130, 0, 0, 0, 0, 0]}\n")
                .find("dry_run.start_joints_deg: outside the joint limits"),
            std::string::npos);
  EXPECT_NE(
      error_for(kGood + "otg: {mode: fancy}\n").find("otg.mode: expected one of {paper, project}"),
      std::string::npos);
}

TEST(ControllerConfig, ShippedExampleIsValid) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path());
  const auto copy = dir.path() / "servo-controller.yaml";
  // The example names the robot relative to bringup/config; point it at the source tree.
  std::ifstream in(VVS_SOURCE_DIR "/bringup/config/servo-controller.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const auto at = text.find("robot: ");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, text.find('\n', at) - at,
               "robot: " VVS_SOURCE_DIR "/hw/models/robots/iiwa14.yaml");
  std::ofstream(copy) << text;
  const auto c = vvs::controller::load_controller_config(copy);
  EXPECT_GT(c.link.bind_port, 0);
}

}  // namespace

namespace {
TEST(ControllerConfig, TheJointAccelerationLimitHoldsInBothOtgModes) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path());
  const auto paper = vvs::controller::load_controller_config(dir.write("a.yaml", kGood));
  EXPECT_NEAR(paper.core.max_joint_acceleration_rad_s2, 3000 * M_PI / 180, 1e-9);
  EXPECT_NEAR(paper.core.max_image_cycle_s, paper.limits.max_image_cycle_s, 0.0);
  // No otg: section: the same limits as an empty one.
  const auto& l = paper.core.otg.limits;
  EXPECT_NEAR(l.max_velocity_m_s, 0.25, 1e-12);
  EXPECT_NEAR(l.max_acceleration_m_s2, 5.0, 1e-12);
  EXPECT_NEAR(l.max_jerk_m_s3, 50.0, 1e-12);
  EXPECT_NEAR(l.max_angular_velocity_rad_s, 60 * M_PI / 180, 1e-12);
  EXPECT_NEAR(l.max_angular_acceleration_rad_s2, 450 * M_PI / 180, 1e-12);
  EXPECT_NEAR(l.max_angular_jerk_rad_s3, 11'000 * M_PI / 180, 1e-9);
  const auto project = vvs::controller::load_controller_config(
      dir.write("b.yaml", kGood + "otg: {mode: project}\n"));
  EXPECT_NEAR(project.core.max_joint_acceleration_rad_s2, 3000 * M_PI / 180, 1e-9);
  std::string set = kGood;
  set.replace(set.find("max_step_deg: 5}"), 16,
              "max_step_deg: 5, max_joint_acceleration_deg_s2: 500}");
  const auto given = vvs::controller::load_controller_config(dir.write("c.yaml", set));
  EXPECT_NEAR(given.core.max_joint_acceleration_rad_s2, 500 * M_PI / 180, 1e-9);
}
}  // namespace

namespace {
TEST(ControllerConfig, CommandsKeepAMarginInsideTheRobotsJointLimits) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path());
  const auto file = vvs::kin::load_robot(VVS_SOURCE_DIR "/hw/models/robots/iiwa14.yaml");
  const auto c = vvs::controller::load_controller_config(dir.write("a.yaml", kGood));
  for (std::size_t i = 0; i < file.limits.size(); ++i) {
    EXPECT_NEAR(c.robot.limits[i].max_rad, file.limits[i].max_rad - M_PI / 180, 1e-12);
    EXPECT_NEAR(c.robot.limits[i].min_rad, file.limits[i].min_rad + M_PI / 180, 1e-12);
  }
  std::string none = kGood;
  none.replace(none.find("max_step_deg: 5}"), 16, "max_step_deg: 5, joint_limit_margin_deg: 0}");
  EXPECT_EQ(
      vvs::controller::load_controller_config(dir.write("b.yaml", none)).robot.limits[5].max_rad,
      file.limits[5].max_rad);
  std::string wide = kGood;
  wide.replace(wide.find("max_step_deg: 5}"), 16, "max_step_deg: 5, joint_limit_margin_deg: 11}");
  EXPECT_NE(error_for(wide).find("control.joint_limit_margin_deg"), std::string::npos)
      << error_for(wide);
}
}  // namespace
