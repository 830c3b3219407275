#include <limits>

#include <gtest/gtest.h>

#include "controller/command_check.hpp"
#include "support/link_fixtures.hpp"

namespace {

using vvs::controller::check_command;
using vvs::controller::CommandLimits;

vvs::v1::ServoCommand good() {
  return vvs::test::full_command().command();
}
// The controller's clock 5 ms after the fixture command was sent.
const std::int64_t kNow = good().send_time_ns() + 5'000'000;
// ... which started a minute before that.
const std::int64_t kStart = good().send_time_ns() - 60'000'000'000;

TEST(CommandCheck, AcceptsAValidServoCommand) {
  EXPECT_TRUE(check_command(good(), {}, kNow, kStart).ok());
}

TEST(CommandCheck, RefusesNaNAndInfinity) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (int field = 0; field < 7; ++field) {
    for (double bad : {nan, inf, -inf}) {
      auto c = good();
      switch (field) {
        case 0:
          c.mutable_delta_position_m()->set_x(bad);
          break;
        case 1:
          c.mutable_delta_position_m()->set_y(bad);
          break;
        case 2:
          c.mutable_delta_position_m()->set_z(bad);
          break;
        case 3:
          c.mutable_delta_rotation_rad()->set_x(bad);
          break;
        case 4:
          c.mutable_delta_rotation_rad()->set_y(bad);
          break;
        case 5:
          c.mutable_delta_rotation_rad()->set_z(bad);
          break;
        default:
          c.set_image_cycle_s(bad);
          break;
      }
      const auto r = check_command(c, {}, kNow, kStart);
      EXPECT_EQ(r.code, vvs::v1::FAULT_CODE_INVALID_COMMAND) << field;
      EXPECT_NE(r.reason.find("NaN or infinite"), std::string::npos);
    }
  }
  // Even a hold carrying NaN is refused: it signals a broken sender.
  auto hold = good();
  hold.set_mode(vvs::v1::COMMAND_MODE_HOLD);
  hold.mutable_delta_position_m()->set_x(nan);
  EXPECT_FALSE(check_command(hold, {}, kNow, kStart).ok());
}

TEST(CommandCheck, RefusesUnknownMode) {
  auto c = good();
  c.set_mode(vvs::v1::COMMAND_MODE_UNSPECIFIED);
  EXPECT_EQ(check_command(c, {}, kNow, kStart).code, vvs::v1::FAULT_CODE_INVALID_COMMAND);
  c.set_mode(static_cast<vvs::v1::CommandMode>(17));
  EXPECT_EQ(check_command(c, {}, kNow, kStart).code, vvs::v1::FAULT_CODE_INVALID_COMMAND);
}

TEST(CommandCheck, StepLimitsNameValueAndLimit) {
  CommandLimits limits;
  limits.max_step_m = 0.020;
  auto c = good();
  c.mutable_delta_position_m()->set_x(0.015);
  c.mutable_delta_position_m()->set_y(0.015);  // |Δp| = 21.2 mm
  c.mutable_delta_position_m()->set_z(0.0);
  const auto r = check_command(c, limits, kNow, kStart);
  EXPECT_EQ(r.code, vvs::v1::FAULT_CODE_STEP_LIMIT);
  EXPECT_EQ(r.reason, "displacement 21.213 mm above the 20.000 mm per-packet limit");

  auto rot = good();
  rot.mutable_delta_rotation_rad()->set_z(0.2);
  EXPECT_EQ(check_command(rot, limits, kNow, kStart).code, vvs::v1::FAULT_CODE_STEP_LIMIT);
}

TEST(CommandCheck, ImageCycleRange) {
  auto c = good();
  c.set_image_cycle_s(0.0);
  EXPECT_EQ(check_command(c, {}, kNow, kStart).code, vvs::v1::FAULT_CODE_INVALID_COMMAND);
  c.set_image_cycle_s(0.5);
  EXPECT_EQ(check_command(c, {}, kNow, kStart).reason,
            "image cycle 500.000 ms outside [1.000, 200.000] ms");
}

TEST(CommandCheck, RefusesCommandsFarFromTheControllersClock) {
  CommandLimits limits;
  limits.max_command_age_s = 0.5;
  const auto sent = good().send_time_ns();
  EXPECT_TRUE(check_command(good(), limits, sent + 400'000'000, kStart).ok());
  const auto old = check_command(good(), limits, sent + 2'000'000'000, kStart);
  EXPECT_EQ(old.code, vvs::v1::FAULT_CODE_STALE_COMMAND);
  EXPECT_EQ(old.reason,
            "command sent 2.000 s from the controller's clock, limit 0.500 s (replayed, or clocks "
            "not synchronised?)");
  // From the future (a sender clock ahead) is refused too; holds as well as servo.
  auto hold = good();
  hold.set_mode(vvs::v1::COMMAND_MODE_HOLD);
  EXPECT_EQ(check_command(hold, limits, sent - 600'000'000, kStart).code,
            vvs::v1::FAULT_CODE_STALE_COMMAND);
  // Extreme times do not overflow.
  auto extreme = good();
  extreme.set_send_time_ns(std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(check_command(extreme, limits, std::numeric_limits<std::int64_t>::max(),
                          std::numeric_limits<std::int64_t>::min())
                .code,
            vvs::v1::FAULT_CODE_STALE_COMMAND);
}

TEST(CommandCheck, RefusesCommandsSentBeforeTheControllerStarted) {
  // A replay recorded before a restart: fresh enough for the age limit, but older
  // than this controller.
  const auto sent = good().send_time_ns();
  const auto r = check_command(good(), {}, sent + 100'000'000, sent + 50'000'000);
  EXPECT_EQ(r.code, vvs::v1::FAULT_CODE_STALE_COMMAND);
  EXPECT_EQ(r.reason, "command sent 0.050 s before this controller started (a replay?)");
}

}  // namespace
