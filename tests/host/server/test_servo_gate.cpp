#include <cmath>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "host/server/cycle_average.hpp"
#include "host/server/servo_gate.hpp"

namespace {

using vvs::estimate::PartEstimate;
using vvs::server::gate;
using vvs::server::GateLimits;
using vvs::server::HoldReason;

PartEstimate tracked(double position_std_m, double rotation_std_rad) {
  PartEstimate e;
  e.tracked = true;
  e.camera_T_part.translation() = Eigen::Vector3d(0, 0, 0.5);
  e.covariance.topLeftCorner<3, 3>() =
      Eigen::Vector3d(1e-12, position_std_m * position_std_m, 0).asDiagonal();
  e.covariance.bottomRightCorner<3, 3>() =
      Eigen::Vector3d(0, 0, rotation_std_rad * rotation_std_rad).asDiagonal();
  return e;
}

TEST(ServoGate, MovesOnlyWhenBothPartsAreTrackedAndCertain) {
  const GateLimits limits{0.001, 0.01};
  const PartEstimate good = tracked(0.0002, 0.002);
  EXPECT_EQ(gate(good, good, limits), HoldReason::none);
  PartEstimate lost = good;
  lost.tracked = false;
  EXPECT_EQ(gate(lost, good, limits), HoldReason::lost_m);
  EXPECT_EQ(gate(good, lost, limits), HoldReason::lost_f);
  EXPECT_EQ(gate(tracked(0.002, 0.002), good, limits), HoldReason::uncertain_m);
  EXPECT_EQ(gate(good, tracked(0.0002, 0.02), limits), HoldReason::uncertain_f);
  PartEstimate nan = good;
  nan.camera_T_part.translation().x() = std::nan("");
  EXPECT_EQ(gate(nan, good, limits), HoldReason::lost_m);
  PartEstimate bad_cov = good;
  bad_cov.covariance(0, 0) = std::nan("");
  EXPECT_EQ(gate(good, bad_cov, limits), HoldReason::uncertain_f);
  // Estimators without a covariance (the paper's) are gated on tracking alone.
  PartEstimate no_cov = good;
  no_cov.covariance.setZero();
  EXPECT_EQ(gate(no_cov, no_cov, limits), HoldReason::none);
}

TEST(ServoGate, TheLargestStdIsAlongTheWorstDirection) {
  PartEstimate e;
  Eigen::Matrix3d c;  // correlated: the worst direction is off the axes
  c << 2, 1.9, 0, 1.9, 2, 0, 0, 0, 0.1;
  e.covariance.topLeftCorner<3, 3>() = c * 1e-6;
  EXPECT_NEAR(e.position_std(), std::sqrt(3.9e-6), 1e-12);
}

TEST(ServoGate, StepLimitKeepsTheTwistsDirection) {
  Eigen::Vector3d dp(0.003, 0.004, 0), dw(0, 0, 0.01);
  EXPECT_DOUBLE_EQ(vvs::server::limit_step(dp, dw, 0.0025, 1.0), 0.5);
  EXPECT_NEAR(dp.norm(), 0.0025, 1e-15);
  EXPECT_NEAR(dp.x() / dp.y(), 0.75, 1e-12);
  EXPECT_NEAR(dw.z(), 0.005, 1e-15) << "the rotation shrinks by the same factor";
  // The rotation limit binds.
  dp = {0.001, 0, 0};
  dw = {0, 0.04, 0};
  EXPECT_DOUBLE_EQ(vvs::server::limit_step(dp, dw, 0.01, 0.01), 0.25);
  EXPECT_NEAR(dp.x(), 0.00025, 1e-15);
  // Within both limits: untouched.
  dp = {0.001, 0, 0};
  dw = {0, 0.001, 0};
  EXPECT_DOUBLE_EQ(vvs::server::limit_step(dp, dw, 0.01, 0.01), 1.0);
  EXPECT_DOUBLE_EQ(dp.x(), 0.001);
}

TEST(ServoGate, SettledNeedsBothPositionAndOrientation) {
  Eigen::Matrix<double, 6, 1> e;
  e << 0.00005, 0, 0, 0, 0, 0.0005;
  EXPECT_TRUE(vvs::server::settled(e, 0.0001, 0.001));
  e[0] = 0.0002;
  EXPECT_FALSE(vvs::server::settled(e, 0.0001, 0.001));
  e[0] = 0;
  e[5] = 0.002;
  EXPECT_FALSE(vvs::server::settled(e, 0.0001, 0.001));
}

TEST(CycleGate, TheControllersLimitsOnT) {
  const vvs::server::CycleLimits limits{0.001, 0.200};
  double t = 0.040;
  EXPECT_EQ(vvs::server::cycle_gate(t, limits), HoldReason::none);
  EXPECT_DOUBLE_EQ(t, 0.040);
  t = 0.200;  // the limit itself is taken (the controller refuses above it)
  EXPECT_EQ(vvs::server::cycle_gate(t, limits), HoldReason::none);
  t = 0.201;  // a slow machine's T: the controller would refuse the SERVO
  EXPECT_EQ(vvs::server::cycle_gate(t, limits), HoldReason::cycle_too_long);
  EXPECT_DOUBLE_EQ(t, 0.201) << "a held frame's T stays as measured";
  t = 0.0004;  // faster than the minimum: sent as the minimum
  EXPECT_EQ(vvs::server::cycle_gate(t, limits), HoldReason::none);
  EXPECT_DOUBLE_EQ(t, 0.001);
  t = std::nan("");
  EXPECT_EQ(vvs::server::cycle_gate(t, limits), HoldReason::cycle_too_long);
  EXPECT_STREQ(vvs::server::to_string(HoldReason::cycle_too_long), "image cycle too long");
}

// Frame by frame as the pipeline does it: T the moving average of the cycles,
// the gate per frame, holds counted per reason. The machine slows down past the
// limit and recovers: SERVO, then HOLD while T is too long, then SERVO again, and
// no SERVO ever carries a T the controller would refuse.
TEST(CycleGate, FramesHoldWhileTIsTooLongAndServoOnceItIsBack) {
  const vvs::server::CycleLimits limits{0.001, 0.200};
  vvs::server::CycleAverage cycle(4, 0.040);
  std::map<HoldReason, int> holds;
  std::string modes;  // S: SERVO, H: HOLD, per frame
  std::int64_t now_ns = 0;
  const auto frame = [&](double dt_s) {
    now_ns += static_cast<std::int64_t>(dt_s * 1e9);
    cycle.tick(now_ns);
    double t = cycle.seconds();
    const HoldReason hold = vvs::server::cycle_gate(t, limits);
    if (hold == HoldReason::none) {
      EXPECT_GE(t, limits.min_s);
      EXPECT_LE(t, limits.max_s);
      modes += 'S';
    } else {
      ++holds[hold];
      modes += 'H';
    }
  };
  for (int i = 0; i < 5; ++i) frame(0.040);
  modes += '|';
  for (int i = 0; i < 6; ++i) frame(0.400);  // the average climbs past 200 ms
  modes += '|';
  for (int i = 0; i < 6; ++i) frame(0.040);  // and comes back
  // T: 40 | 130 220 310 400 400 400 | 310 220 130 40 40 40 ms.
  EXPECT_EQ(modes, "SSSSS|SHHHHH|HHSSSS");
  EXPECT_EQ(holds[HoldReason::cycle_too_long], 7);
  // Faster than the minimum: still servoing, at the minimum.
  vvs::server::CycleAverage fast(4, 0.040);
  for (int i = 0; i < 5; ++i) fast.tick(i * 200'000);  // 0.2 ms cycles
  double t = fast.seconds();
  EXPECT_EQ(vvs::server::cycle_gate(t, limits), HoldReason::none);
  EXPECT_DOUBLE_EQ(t, 0.001);
}

}  // namespace

TEST(HandAgreement, AnEstimateThatStaysPutWhileTheHandMovesDisagrees) {
  vvs::server::HandAgreement a;
  // A constant offset (camera_to_base or grasp error) is no disagreement.
  const Eigen::Vector3d offset(0.004, -0.002, 0.003);
  const Eigen::Vector3d start(0.02, 0.01, 0.5);
  EXPECT_DOUBLE_EQ(a.update(start + offset, start), 0.0);
  for (int k = 1; k <= 10; ++k) {
    const Eigen::Vector3d hand = start + k * Eigen::Vector3d(0.001, 0, -0.0005);
    EXPECT_NEAR(a.update(hand + offset, hand), 0.0, 1e-12) << "following the hand, frame " << k;
  }
  // The estimate stops while the hand goes on: the disagreement is the hand's motion since.
  const Eigen::Vector3d stuck = start + 10 * Eigen::Vector3d(0.001, 0, -0.0005) + offset;
  double d = 0;
  for (int k = 11; k <= 20; ++k) {
    const Eigen::Vector3d hand = start + k * Eigen::Vector3d(0.001, 0, -0.0005);
    const double now = a.update(stuck, hand);
    EXPECT_GT(now, d);
    d = now;
  }
  EXPECT_NEAR(d, 10 * Eigen::Vector3d(0.001, 0, -0.0005).norm(), 1e-12);
}
