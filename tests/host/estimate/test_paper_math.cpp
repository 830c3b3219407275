// The paper's closed forms: hybrid depth (13)-(14) and its least-squares
// variant on exact inputs, and the noise weights (7)-(8) on injected noise.
#include <random>

#include <gtest/gtest.h>

#include "host/estimate/paper_math.hpp"
#include "support/estimator_fixture.hpp"

namespace vvs::estimate {
namespace {

TEST(HybridDepth, EqualsTheGeometricDepthOnExactInputs) {
  const auto rig =
      camera::load_stereo_calibration(VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml");
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d pl(u(rng), u(rng), 0.5 + u(rng));
    const Eigen::Vector3d pr = rig.right_T_left * pl;
    for (bool lsq : {false, true}) {
      const HybridDepth h =
          lsq ? hybrid_depth_lsq(rig.left_T_right, pl.x(), pl.y(), pr.x(), pr.y())
              : hybrid_depth_paper(rig.left_T_right, pl.x(), pl.y(), pr.x(), pr.y());
      ASSERT_TRUE(h.ok);
      EXPECT_NEAR(h.z_left, pl.z(), 1e-9) << (lsq ? "lsq" : "paper");
      EXPECT_NEAR(h.z_right, pr.z(), 1e-9) << (lsq ? "lsq" : "paper");
    }
  }
}

TEST(HybridDepth, ThePapersSumOfRowsDegeneratesTheLeastSquaresDoesNot) {
  // R13 + R23 = 0: any rotation about the axis (1, 1, 0).
  Eigen::Isometry3d lr = Eigen::Isometry3d::Identity();
  lr.linear() = Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  ASSERT_NEAR(lr.linear()(0, 2) + lr.linear()(1, 2), 0.0, 1e-12);
  lr.translation() = Eigen::Vector3d(-0.27, -0.15, 0.12);
  const Eigen::Vector3d pr(0.01, 0.02, 0.45);
  const Eigen::Vector3d pl = lr * pr;
  EXPECT_FALSE(hybrid_depth_paper(lr, pl.x(), pl.y(), pr.x(), pr.y()).ok);
  const HybridDepth h = hybrid_depth_lsq(lr, pl.x(), pl.y(), pr.x(), pr.y());
  ASSERT_TRUE(h.ok);
  EXPECT_NEAR(h.z_left, pl.z(), 1e-9);
}

TEST(NoiseWeights, FollowTheNoiseInjectedIntoEachCamera) {
  render::GlContext ctx{render::GlContextOptions{}};
  synth::Generator g(ctx, testing::spec("cd", "static", 2.0, 5.0, 2));
  synth::StereoFrame a, b;
  g.frame(0, a);
  g.frame(1, b);
  const cv::Rect roi(200, 120, 240, 240);
  const double vl = noise_variance(a.left, b.left, roi);
  const double vr = noise_variance(a.right, b.right, roi);
  // σ² of 4 and 25 (8-bit rounding adds 1/12 to each; saturation is rare here).
  EXPECT_NEAR(vl, 4.0 + 1.0 / 12, 0.4);
  EXPECT_NEAR(vr, 25.0 + 1.0 / 12, 2.0);
  const auto w = camera_weights(vl, vr);
  EXPECT_NEAR(w[0], 25.0 / 29.0, 0.02);
  EXPECT_NEAR(w[0] + w[1], 1.0, 1e-12);
  EXPECT_EQ(camera_weights(0, 0)[0], 0.5);
  EXPECT_EQ(noise_variance(a.left, a.left, roi), 0.0);
}

}  // namespace
}  // namespace vvs::estimate
