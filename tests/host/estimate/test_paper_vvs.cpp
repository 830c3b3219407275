// The paper's estimators (WLS, hybrid, hybrid with least-squares depth)
// converge from a perturbed start on noiseless and noisy stereo pairs.
#include "support/estimator_fixture.hpp"

namespace vvs::estimate {
namespace {

using testing::EstimatorTest;

TEST_F(EstimatorTest, ThePapersMethodsConvergeFromFiveMillimetresAndThreeDegreesOff) {
  for (const char* method : {"paper-wls", "paper-hybrid", "paper-hybrid-lsq"}) {
    for (double noise : {0.0, 5.0}) {
      SCOPED_TRACE(::testing::Message() << method << ", noise " << noise);
      Eigen::Isometry3d start, truth;
      PartEstimate last;
      const auto est = run(
          testing::spec("cd", "static", noise, noise, 9), method,
          [&](const Eigen::Isometry3d& x) { return start = testing::perturbed(x, 5, 3); },
          [&](int, int, const synth::StereoFrame& f, const std::vector<PartEstimate>& out) {
            EXPECT_GT(out[0].renders, 0);
            last = out[0];
            truth = f.truth.camera_T_part[0];
          });
      EXPECT_EQ(est->name(), method);
      const PoseError before = pose_error(start, truth);
      const PoseError after = pose_error(last.camera_T_part, truth);
      EXPECT_LT(after.translation_m.norm(), 0.5e-3) << after.translation_m.transpose() * 1e3;
      EXPECT_LT(after.rotation_rad.norm(), 0.6 * M_PI / 180)
          << after.rotation_rad.transpose() * 180 / M_PI;
      EXPECT_LT(after.translation_m.norm(), 0.1 * before.translation_m.norm());
      // (7): equal noise in both cameras gives equal weights (none at frame 0).
      if (noise > 0) {
        EXPECT_NEAR(last.weight[0], 0.5, 0.05);
      }
    }
  }
}

TEST_F(EstimatorTest, ThePapersMethodsStartFromAKnownMotion) {
  // As ours: told the part's motion since the last frame (the hand's, in the
  // cell), the next frame starts from it. Started 5 mm and 3 deg off, one
  // frame's descent alone does not get there; told the motion, it is there.
  synth::Generator g(ctx, testing::spec("cd", "static", 0, 0, 2));
  synth::StereoFrame f;
  g.frame(1, f);
  const Eigen::Isometry3d truth = f.truth.camera_T_part[0];
  const Eigen::Isometry3d start = testing::perturbed(truth, 5, 3);
  double error_mm[2] = {0, 0};
  for (int told = 0; told < 2; ++told) {
    auto est =
        make_estimator(estimator_config("paper-wls"), ctx, g.rig(), testing::meshes(g.info()));
    est->start(0, start);
    if (told) est->predict_motion(0, truth * start.inverse());
    std::vector<PartEstimate> out;
    est->track(f.left, f.right, out);
    error_mm[told] = pose_error(out[0].camera_T_part, truth).translation_m.norm() * 1e3;
  }
  EXPECT_GT(error_mm[0], 1.0) << "the premise: one frame's descent from 5 mm off";
  EXPECT_LT(error_mm[1], 0.1);
}

// The settings are typed: a command line's key=value goes through the same
// strict reader as a configuration file, and every refusal names the key.
TEST(EstimatorConfig, SettingsAreTypedAndRefusalsNameTheKey) {
  const auto refused = [](std::string_view method, const std::vector<std::string>& kv,
                          const std::string& expected) {
    try {
      estimator_config(method, kv);
      ADD_FAILURE() << "accepted: " << expected;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  refused("paper-sgd", {}, "--set: method");
  refused("ours", {"levels=9"}, "--set: settings.levels");
  refused("ours", {"levels=2.5"}, "--set: settings.levels");
  refused("ours", {"lvls=2"}, "--set: settings.lvls: unknown key");
  refused("ours", {"eta_t=1e-9"}, "settings.eta_t: unknown key");  // the paper's, not ours
  refused("paper-wls", {"eta_t=-1"}, "--set: settings.eta_t");
  refused("ours", {"learn_appearance=maybe"}, "--set: settings.learn_appearance");
  refused("ours", {"light_direction=1,2"}, "--set: settings.light_direction");
  refused("ours", {"levels"}, "'levels' is not key=value");
  // Nothing YAML reads as structure: a comment, a second key, a quote.
  refused("ours", {"levels=2 # 3"}, "'levels=2 # 3' is not key=value");
  refused("ours", {"levels=2\n  max_points: 20"}, "is not key=value");
  refused("ours", {"levels: 2=2"}, "is not key=value");
  refused("ours\"", {}, "--set: method");

  const EstimatorConfig ours = estimator_config(
      "ours", {"levels=2", "learn_appearance=false", "light_direction=0.18,0.31,-0.93"});
  EXPECT_EQ(ours.ours.levels, 2);
  EXPECT_FALSE(ours.ours.learn_appearance);
  EXPECT_EQ(ours.ours.shading.light_direction, Eigen::Vector3d(0.18, 0.31, -0.93));
  EXPECT_EQ(ours.ours.max_iterations, PhotometricOptions{}.max_iterations);  // untouched
  const EstimatorConfig paper = estimator_config("paper-hybrid", {"eta_t=1e-9"});
  EXPECT_EQ(paper.paper.mode, "hybrid");
  EXPECT_EQ(paper.paper.eta_t, 1e-9);

  // The same section in a configuration file.
  auto file = ConfigFile::parse(
      "estimator: {method: ours, settings: {levels: 2, light_direction: [0, 0, -1]}}\n", "vs.yaml");
  auto section = file.root().section("estimator");
  const EstimatorConfig from_file = read_estimator_config(section);
  file.finish();
  EXPECT_EQ(from_file.ours.levels, 2);
  EXPECT_EQ(from_file.ours.shading.light_direction, Eigen::Vector3d(0, 0, -1));
}

}  // namespace
}  // namespace vvs::estimate
