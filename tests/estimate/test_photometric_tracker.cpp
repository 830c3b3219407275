// Our estimator on synthetic stereo frames: convergence from a perturbed
// start, noise, tracking the Table II motion, loss and recovery.
#include <cmath>

#include "estimate/estimator_fixture.hpp"

namespace vvs::estimate {
namespace {

using testing::EstimatorTest;

void expect_close(const Eigen::Isometry3d& est, const Eigen::Isometry3d& truth, double mm,
                  double deg) {
  const PoseError e = pose_error(est, truth);
  EXPECT_LT(e.translation_m.cwiseAbs().maxCoeff(), mm * 1e-3) << e.translation_m.transpose() * 1e3;
  EXPECT_LT(e.rotation_rad.cwiseAbs().maxCoeff(), deg * M_PI / 180)
      << e.rotation_rad.transpose() * 180 / M_PI;
}

TEST_F(EstimatorTest, OursConvergesFromFiveMillimetresAndThreeDegreesOff) {
  for (double noise : {0.0, 2.0, 5.0}) {
    SCOPED_TRACE(::testing::Message() << "noise " << noise);
    synth::Generator g(ctx, testing::spec("cd", "static", noise, noise, 4));
    auto est = make_estimator("ours", ctx, g.rig(), testing::meshes(g.info()));
    synth::StereoFrame f;
    g.frame(0, f);
    est->start(0, testing::perturbed(f.truth.camera_T_part[0], 5, 3));
    std::vector<PartEstimate> out;
    for (int k = 1; k < g.info().frames; ++k) {
      g.frame(k, f);
      est->track(f.left, f.right, out);
      ASSERT_EQ(out.size(), 1u);
      EXPECT_TRUE(out[0].tracked) << "frame " << k;
    }
    // Tilting the nearly frontal disc about an in-plane axis by 0.1° moves
    // its rim by about 0.015 px: rotation tolerances follow that physics.
    expect_close(out[0].camera_T_part, f.truth.camera_T_part[0], 0.02 + 0.01 * noise, 0.3);
  }
}

}  // namespace
}  // namespace vvs::estimate
