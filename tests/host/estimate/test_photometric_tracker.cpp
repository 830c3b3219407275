// Our estimator on synthetic stereo frames: convergence from a perturbed
// start, noise, tracking the Table II motion, loss and recovery.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>

#include "support/estimator_fixture.hpp"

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
    Eigen::Isometry3d estimate, truth;
    run(
        testing::spec("cd", "static", noise, noise, 4), "ours",
        [](const Eigen::Isometry3d& x) { return testing::perturbed(x, 5, 3); },
        [&](int k, int, const synth::StereoFrame& f, const std::vector<PartEstimate>& out) {
          ASSERT_EQ(out.size(), 1u);
          EXPECT_TRUE(out[0].tracked) << "frame " << k;
          estimate = out[0].camera_T_part;
          truth = f.truth.camera_T_part[0];
        });
    // Tilting the nearly frontal disc about an in-plane axis by 0.1° moves
    // its rim by about 0.015 px: rotation tolerances follow that physics.
    expect_close(estimate, truth, 0.02 + 0.01 * noise, 0.3);
  }
}

// Images lit by a lamp away from the cameras, with highlights, of parts
// without texture: the renderer's headlight predicts every face's grey wrong.
// The appearance learned per region keeps the pose where the geometry says.
TEST_F(EstimatorTest, OursIsNotBiasedByALampAwayFromTheCameras) {
  auto s = testing::spec("plug-jack", "static", 2, 2, 8);
  s.shading.light_direction = Eigen::Vector3d(0.5, -0.6, -0.6);  // up, right, towards the cameras
  s.shading.ambient = 0.25;
  s.shading.diffuse = 0.85;
  s.shading.specular = 0.3;
  s.untextured = true;
  const auto error_with = [&](const std::vector<std::string>& settings) {
    std::array<double, 2> worst_mm{}, worst_deg{};
    int lost = 0;
    run(
        s, "ours", [](const Eigen::Isometry3d& x) { return testing::perturbed(x, 0.5, 0.3); },
        [&](int k, int n, const synth::StereoFrame& f, const std::vector<PartEstimate>& out) {
          for (std::size_t i = 0; i < out.size(); ++i) {
            lost += out[i].tracked ? 0 : 1;
            if (k + 1 < n) continue;
            const PoseError e = pose_error(out[i].camera_T_part, f.truth.camera_T_part[i]);
            worst_mm[i] = e.translation_m.cwiseAbs().maxCoeff() * 1e3;
            worst_deg[i] = e.rotation_rad.cwiseAbs().maxCoeff() * 180 / M_PI;
          }
        },
        settings);
    std::printf("learn_appearance=%s: lost %d, plug %.3f mm %.3f deg, jack %.3f mm %.3f deg\n",
                settings.empty() ? "true" : "false", lost, worst_mm[1], worst_deg[1], worst_mm[0],
                worst_deg[0]);
    return std::make_tuple(lost, worst_mm, worst_deg);
  };
  const auto [lost, mm, deg] = error_with({});
  EXPECT_EQ(lost, 0);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_LT(mm[i], 0.1) << "part " << i;
    EXPECT_LT(deg[i], 0.1) << "part " << i;
  }
  // Taking the render's shading as it is, the same frames end further off.
  const auto [lost_fixed, mm_fixed, deg_fixed] = error_with({"learn_appearance=false"});
  EXPECT_GT(std::max(mm_fixed[0], mm_fixed[1]) + lost_fixed, std::max(mm[0], mm[1]));
}

// The jack turns 81° along the Table II path under a lamp 21° off the optical
// axis, with highlights: gains learned per face at one pose go stale as the
// faces turn. Estimating the scene's light keeps every frame tracked and
// right (within 1 mm and 1° per axis); with the headlight model kept, the jack
// is lost on the way (100 of 140 frames tracked when this was written).
TEST_F(EstimatorTest, OursFollowsAPartTurningUnderALampAwayFromTheCameras) {
  auto s = testing::spec("plug-jack", "table2", 2, 2, 0);
  s.fps = 10;
  s.shading.light_direction = Eigen::Vector3d(0.18, 0.31, -0.93);
  s.shading.ambient = 0.3;
  s.shading.diffuse = 0.8;
  s.shading.specular = 0.25;
  s.shading.shininess = 30;
  const auto track_with = [&](const std::vector<std::string>& settings) {
    std::vector<ErrorStats> stats(2);
    run(
        s, "ours", [](const Eigen::Isometry3d& x) { return x; },
        [&](int, int, const synth::StereoFrame& f, const std::vector<PartEstimate>& out) {
          for (std::size_t i = 0; i < out.size(); ++i) {
            if (out[i].tracked)
              stats[i].add(pose_error(out[i].camera_T_part, f.truth.camera_T_part[i]));
            else
              stats[i].add_lost();
          }
        },
        settings);
    return stats;
  };
  const auto lit = track_with({});
  for (const ErrorStats& st : lit) {
    EXPECT_EQ(st.tracked(), st.frames()) << st.summary();
    EXPECT_EQ(st.wrong(), 0) << st.summary();
  }
  const auto headlight = track_with({"estimate_light=false"});
  EXPECT_LT(headlight[0].tracked() - headlight[0].wrong(), lit[0].tracked())
      << headlight[0].summary();
}

TEST_F(EstimatorTest, OursTracksTheFastTableTwoMotionInEveryFrame) {
  // The Table II path in 3.5 s, at 25 frames/s: up to 4 mm and 2° per frame.
  auto s = testing::spec("cd", "table2-fast", 2, 2, 0);
  s.fps = 25;
  ErrorStats stats;
  run(s, "ours", [&](int, int, const synth::StereoFrame& f, const std::vector<PartEstimate>& out) {
    if (out[0].tracked) {
      stats.add(pose_error(out[0].camera_T_part, f.truth.camera_T_part[0]));
    } else {
      stats.add_lost();
    }
    EXPECT_TRUE(out[0].covariance.allFinite());
  });
  EXPECT_EQ(stats.tracked(), stats.frames()) << stats.summary();
  const auto mean = stats.mean_abs();
  for (int a = 0; a < 3; ++a) {
    EXPECT_LT(mean[static_cast<std::size_t>(a)], 0.05e-3) << stats.summary();
    EXPECT_LT(mean[static_cast<std::size_t>(a) + 3], 0.1 * M_PI / 180) << stats.summary();
  }
}

TEST_F(EstimatorTest, OursStartsFromAKnownMotion) {
  // The fast Table II path at 6 frames/s: up to 17 mm and 8° between frames,
  // more than one frame's refinement reaches from the last pose. Told each
  // frame's motion (as the vision server tells it the hand's), the tracker
  // starts there and keeps the part in every frame with fewer iterations.
  auto s = testing::spec("cd", "table2-fast", 2, 2, 0);
  s.fps = 6;
  synth::Generator g(ctx, s);
  int iterations[2] = {0, 0}, tracked[2] = {0, 0};
  double worst_mm = 0;
  for (int told = 0; told < 2; ++told) {
    auto est = make_estimator(estimator_config("ours"), ctx, g.rig(), testing::meshes(g.info()));
    synth::StereoFrame f;
    g.frame(0, f);
    est->start(0, f.truth.camera_T_part[0]);
    Eigen::Isometry3d last = f.truth.camera_T_part[0];
    std::vector<PartEstimate> out;
    for (int k = 1; k < g.info().frames; ++k) {
      g.frame(k, f);
      if (told) est->predict_motion(0, f.truth.camera_T_part[0] * last.inverse());
      last = f.truth.camera_T_part[0];
      est->track(f.left, f.right, out);
      iterations[told] += out[0].iterations;
      if (out[0].tracked) ++tracked[told];
      if (told)
        worst_mm =
            std::max(worst_mm, pose_error(out[0].camera_T_part, last).translation_m.norm() * 1e3);
    }
  }
  const int frames = g.info().frames - 1;
  EXPECT_LT(tracked[0], frames) << "the premise: beyond what the last pose alone reaches";
  EXPECT_EQ(tracked[1], frames);
  EXPECT_LT(worst_mm, 0.1);
  EXPECT_LT(iterations[1], iterations[0]) << "told " << iterations[1] << ", not told "
                                          << iterations[0] << " (tracked " << tracked[0] << ")";
  std::printf("not told: %d of %d frames tracked, %d iterations; told: %d\n", tracked[0], frames,
              iterations[0], iterations[1]);
}

TEST_F(EstimatorTest, OursReportsLossWhenThePartLeavesAndRecoversWhenItReturns) {
  auto s = testing::spec("cd", "leave-view", 2, 2, 0);
  s.fps = 50;
  int lost_mid = 0, wrong_but_tracked = 0, frames = 0;
  bool tracked_at_end = false;
  run(s, "ours",
      [&](int k, int n, const synth::StereoFrame& f, const std::vector<PartEstimate>& out) {
        frames = n;
        const PoseError e = pose_error(out[0].camera_T_part, f.truth.camera_T_part[0]);
        if (out[0].tracked && e.translation_m.norm() > 2e-3) ++wrong_but_tracked;
        if (k > n * 2 / 5 && k < n * 3 / 5 && !out[0].tracked) ++lost_mid;
        if (k == n - 1) tracked_at_end = out[0].tracked && e.translation_m.norm() < 0.1e-3;
      });
  EXPECT_GT(lost_mid, frames / 10) << "the part was out of view: loss must be reported";
  EXPECT_EQ(wrong_but_tracked, 0) << "a wrong pose was reported as tracked";
  EXPECT_TRUE(tracked_at_end) << "tracking must recover when the part is back";
}

// A part last seen far from where it stood (it left the view fast, or the
// estimate was moved by a wrong motion) and then back on its fixture: the
// search while lost covers where it last stood still, not only the last good
// pose 150 mm away (beyond the 60 mm search radius).
TEST_F(EstimatorTest, OursFindsAPartBackWhereItLastStoodStill) {
  synth::Generator g(ctx, testing::spec("plug-jack", "static", 2, 2, 16));
  auto est = make_estimator(estimator_config("ours"), ctx, g.rig(), testing::meshes(g.info()));
  synth::StereoFrame f;
  g.frame(0, f);
  for (std::size_t i = 0; i < f.truth.camera_T_part.size(); ++i)
    est->start(static_cast<int>(i), f.truth.camera_T_part[i]);
  std::vector<PartEstimate> out;
  int lost = 0;
  for (int k = 1; k < g.info().frames; ++k) {
    if (k == 6)  // the jack's estimate sent 150 mm away
      est->predict_motion(0, Eigen::Isometry3d(Eigen::Translation3d(0.15, 0, 0)));
    g.frame(k, f);
    est->track(f.left, f.right, out);
    lost += out[0].tracked ? 0 : 1;
    if (out[0].tracked) {
      const PoseError e = pose_error(out[0].camera_T_part, f.truth.camera_T_part[0]);
      EXPECT_LT(e.translation_m.cwiseAbs().maxCoeff(), 1e-3) << "frame " << k;
    }
  }
  EXPECT_GE(lost, 1) << "the jack's estimate was 150 mm off: it must be reported lost";
  ASSERT_TRUE(out[0].tracked) << "the jack was never found back";
  g.frame(g.info().frames - 1, f);
  const PoseError e = pose_error(out[0].camera_T_part, f.truth.camera_T_part[0]);
  EXPECT_LT(e.translation_m.cwiseAbs().maxCoeff(), 0.1e-3);
}

TEST_F(EstimatorTest, OursNeverReportsAWrongPoseAsTrackedUnderOcclusion) {
  // A bar sweeps across the CD and hides its label: the spin about its axis
  // is then unobserved. Frames may be reported lost, never wrong.
  auto s = testing::spec("cd", "table2-fast", 2, 2, 0);
  s.fps = 25;
  s.occlusion = true;
  int tracked = 0, frames = 0;
  run(s, "ours",
      [&](int k, int n, const synth::StereoFrame& f, const std::vector<PartEstimate>& out) {
        frames = n;
        if (!out[0].tracked) return;
        ++tracked;
        const PoseError e = pose_error(out[0].camera_T_part, f.truth.camera_T_part[0]);
        EXPECT_LT(e.translation_m.norm(), 0.5e-3) << "frame " << k;
        EXPECT_LT(e.rotation_rad.norm(), 0.5 * M_PI / 180) << "frame " << k;
      });
  EXPECT_GT(tracked, frames / 3);  // before the bar arrives, at least
}

TEST_F(EstimatorTest, OursPerCameraNoiseEstimateFollowsTheInjectedNoise) {
  std::vector<PartEstimate> out;
  run(testing::spec("plug-jack", "static", 1.0, 6.0, 3), "ours",
      [&](int, int, const synth::StereoFrame&, const std::vector<PartEstimate>& o) { out = o; });
  ASSERT_EQ(out.size(), 2u);
  for (const auto& e : out) {
    EXPECT_TRUE(e.tracked);
    // The right camera is 6x noisier: its residual scale is clearly larger and
    // the (7)-style weight of the left camera near 36/37.
    EXPECT_GT(e.noise_sigma[1], 2.0 * e.noise_sigma[0]);
    EXPECT_GT(e.weight[0], 0.8);
  }
}

}  // namespace
}  // namespace vvs::estimate
