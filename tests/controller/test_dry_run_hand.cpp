#include <gtest/gtest.h>

#include "controller/dry_run_hand.hpp"
#include "support/link_fixtures.hpp"

namespace {

TEST(DryRunHand, IntegratesServoCommandsInTheBaseFrame) {
  vvs::controller::DryRunHand hand;
  auto e = vvs::test::full_command();
  auto& c = *e.mutable_command();
  c.mutable_delta_rotation_rad()->set_x(0);
  c.mutable_delta_rotation_rad()->set_y(0);
  c.mutable_delta_rotation_rad()->set_z(M_PI / 2 / 10);
  for (int i = 0; i < 10; ++i) hand.apply(c);
  EXPECT_TRUE(hand.base_T_hand().translation().isApprox(Eigen::Vector3d(0.01, -0.02, 0.005)));
  const Eigen::Matrix3d expected = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).matrix();
  EXPECT_TRUE(hand.base_T_hand().linear().isApprox(expected, 1e-12));
}

TEST(DryRunHand, HoldAndStopDoNotMove) {
  vvs::controller::DryRunHand hand;
  auto c = vvs::test::full_command().command();
  c.set_mode(vvs::v1::COMMAND_MODE_HOLD);
  hand.apply(c);
  c.set_mode(vvs::v1::COMMAND_MODE_STOP);
  hand.apply(c);
  EXPECT_TRUE(hand.base_T_hand().isApprox(Eigen::Isometry3d::Identity()));
}

}  // namespace
