// The PBVS law (1)-(2) against hand-computed cases: gain and frame change,
// the S(T_M^H) coupling, the goal composed as a transform, and the paper's
// angle arithmetic (equal for small angles, wrong for large ones).
#include <cmath>

#include <gtest/gtest.h>

#include "host/pbvs/pbvs_law.hpp"

namespace vvs::pbvs {
namespace {

Eigen::Isometry3d pose(const Eigen::Vector3d& p, const Eigen::Matrix3d& r) {
  Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
  x.translation() = p;
  x.linear() = r;
  return x;
}

Eigen::Matrix3d rz(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

TEST(PbvsLaw, ATranslationErrorIsScaledByTheGainAndTurnedIntoTheBaseFrame) {
  PbvsParameters k;
  k.gain = 0.5;
  PbvsInput in;
  in.left_T_f = pose({0.02, 0.01, 0.5}, Eigen::Matrix3d::Identity());
  in.f_T_goal = pose({0.01, 0.01, 0.01}, Eigen::Matrix3d::Identity());
  in.left_T_m = pose({0.03 + 0.01, 0.02, 0.51}, Eigen::Matrix3d::Identity());  // 10 mm off in x
  PbvsOutput out = pbvs_step(k, in);
  EXPECT_TRUE(out.dp.isApprox(Eigen::Vector3d(-0.005, 0, 0), 1e-12)) << out.dp.transpose();
  EXPECT_LT(out.dw.norm(), 1e-12);
  // Σ_L turned 90° about z from Σ: left x is base -y, so the command is +y.
  k.base_to_left = rz(M_PI / 2);
  out = pbvs_step(k, in);
  EXPECT_TRUE(out.dp.isApprox(Eigen::Vector3d(0, 0.005, 0), 1e-12)) << out.dp.transpose();
}

TEST(PbvsLaw, TheFineApproachLowersTheGainLinearlyToFineGainAtTheGoal) {
  PbvsParameters k;
  k.gain = 0.4;
  k.fine_gain = 0.1;
  k.fine_m = 0.001;
  k.fine_rad = 0.01;
  Eigen::Matrix<double, 6, 1> e = Eigen::Matrix<double, 6, 1>::Zero();
  EXPECT_DOUBLE_EQ(effective_gain(k, e), 0.1);
  e[0] = 0.0005;  // half the position band: half-way between the gains
  EXPECT_DOUBLE_EQ(effective_gain(k, e), 0.25);
  e[4] = 0.0075;  // the rotation ratio is larger (0.75): it decides
  EXPECT_DOUBLE_EQ(effective_gain(k, e), 0.1 + 0.3 * 0.75);
  e[0] = 0.05;  // outside the band: the full gain, and no more
  EXPECT_DOUBLE_EQ(effective_gain(k, e), 0.4);
  // Continuous at the band's edge, and monotonic in the error.
  double last = 0.1;
  for (double x = 0.0001; x <= 0.0015; x += 0.0001) {
    Eigen::Matrix<double, 6, 1> ex = Eigen::Matrix<double, 6, 1>::Zero();
    ex[1] = x;
    const double g = effective_gain(k, ex);
    EXPECT_GE(g, last);
    EXPECT_LE(g - last, 0.031);
    last = g;
  }
  // The step uses it: 0.2 mm off in x moves 0.16 * 0.2 mm back.
  PbvsInput in;
  in.left_T_m = pose({0.0002, 0, 0.5}, Eigen::Matrix3d::Identity());
  in.left_T_f = pose({0, 0, 0.5}, Eigen::Matrix3d::Identity());
  EXPECT_TRUE(pbvs_step(k, in).dp.isApprox(Eigen::Vector3d(-0.16 * 0.0002, 0, 0), 1e-12));
  k.fine_gain = 0;  // off: the gain throughout
  EXPECT_DOUBLE_EQ(effective_gain(k, Eigen::Matrix<double, 6, 1>::Zero()), 0.4);
}

TEST(PbvsLaw, TheHandToObjectOffsetCouplesRotationIntoTranslation) {
  // M sits at its goal position but turned θ about z; the hand is 0.1 m from
  // M's origin along x. Turning back by λθ about the hand would swing M's origin
  // by (−λθ ẑ) × T = (0, −0.1 λθ, 0): the hand moves the opposite way.
  const double theta = 0.02, gain = 0.5;
  PbvsParameters k;
  k.gain = gain;
  PbvsInput in;
  in.left_T_f = pose({0, 0, 0.5}, Eigen::Matrix3d::Identity());
  in.left_T_m = pose({0, 0, 0.5}, rz(theta));
  in.hand_to_m_left = Eigen::Vector3d(0.1, 0, 0);
  const PbvsOutput out = pbvs_step(k, in);
  EXPECT_NEAR(out.dw.z(), -gain * theta, 1e-12);
  EXPECT_NEAR(out.dp.x(), 0, 1e-12);
  EXPECT_NEAR(out.dp.y(), gain * 0.1 * theta, 1e-12);
  EXPECT_NEAR(out.dp.z(), 0, 1e-12);
}

TEST(PbvsLaw, TheGoalIsTheTaughtPoseComposedWithObjectF) {
  // F turned 50° about z, the taught relative pose 10 mm along F's own x and
  // turned 30° about F's x: M exactly there has zero SO(3) error.
  PbvsParameters k;
  PbvsInput in;
  in.left_T_f = pose({0.01, -0.02, 0.45}, rz(50 * M_PI / 180));
  in.f_T_goal =
      pose({0.01, 0, 0},
           Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix());
  in.left_T_m = in.left_T_f * in.f_T_goal;
  const PbvsOutput so3 = pbvs_step(k, in);
  EXPECT_LT(so3.error.norm(), 1e-12);
  // The paper's arithmetic adds p_r in Σ_L (not in F's frame) and adds angle
  // triples: at this pose it sees an error that is not there.
  k.orientation = OrientationError::paper;
  const PbvsOutput paper = pbvs_step(k, in);
  EXPECT_GT(paper.error.head<3>().norm(), 0.003);
}

TEST(PbvsLaw, BothOrientationModesAgreeForSmallAnglesAndTheSo3ErrorIsTheTrueAngle) {
  PbvsParameters k;
  PbvsInput in;
  in.left_T_f = pose({0, 0, 0.5}, Eigen::Matrix3d::Identity());
  const Eigen::Vector3d small(0.001, -0.002, 0.0015);
  in.left_T_m = pose({0, 0, 0.5}, from_rpy(small));
  const PbvsOutput so3 = pbvs_step(k, in);
  k.orientation = OrientationError::paper;
  const PbvsOutput paper = pbvs_step(k, in);
  EXPECT_LT((so3.error.tail<3>() - paper.error.tail<3>()).norm(), 1e-5);
  // 120° about a skew axis: the SO(3) error's norm is the angle; the angle
  // triples' difference is not.
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -1).normalized();
  in.left_T_m = pose({0, 0, 0.5}, Eigen::AngleAxisd(2.0944, axis).toRotationMatrix());
  k.orientation = OrientationError::so3;
  const PbvsOutput big = pbvs_step(k, in);
  EXPECT_NEAR(big.error.tail<3>().norm(), 2.0944, 1e-9);
  EXPECT_TRUE(big.error.tail<3>().normalized().isApprox(axis, 1e-9));
  k.orientation = OrientationError::paper;
  EXPECT_GT(std::abs(pbvs_step(k, in).error.tail<3>().norm() - 2.0944), 0.1);
}

TEST(PbvsLaw, RollPitchYawRoundTrips) {
  for (const Eigen::Vector3d& v : {Eigen::Vector3d(0.3, -0.4, 1.2),
                                   Eigen::Vector3d(-2.9, 1.1, -0.2), Eigen::Vector3d(0, 0, 0)})
    EXPECT_TRUE(rpy(from_rpy(v)).isApprox(v, 1e-12) || v.isZero()) << v.transpose();
  EXPECT_LT(rpy(Eigen::Matrix3d::Identity()).norm(), 1e-15);
}

}  // namespace
}  // namespace vvs::pbvs
