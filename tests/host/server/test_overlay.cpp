#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "host/pbvs/pbvs_law.hpp"
#include "host/server/overlay.hpp"
#include "host/server/vision_setup.hpp"
#include "host/synth/generator.hpp"
#include "support/temp_dir.hpp"

namespace {

// The overlay's outline of a part lies on the part's silhouette in the image:
// drawn at the true pose over a synthetic frame, every pixel in the tracked
// colour is within 2 px of the part's rendered edge, and there are enough of them.
TEST(Overlay, OutlinesLieOnTheSilhouetteAndLostPartsAreRed) {
  vvs::test::TempDir dir;
  vvs::render::GlContext gl;
  vvs::synth::GeneratorSpec spec;
  spec.calibration = VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml";
  spec.parts_dir = VVS_SOURCE_DIR "/hw/models/parts";
  spec.scene = "plug-jack";
  spec.motion = "static";
  spec.supersample = 1;
  vvs::synth::Generator gen(gl, spec);
  vvs::synth::StereoFrame frame;
  gen.frame(0, frame);
  const auto rig = vvs::camera::load_stereo_calibration(spec.calibration);
  std::vector<vvs::parts::Mesh> meshes;
  std::vector<vvs::estimate::PartEstimate> est(2);
  for (std::size_t i = 0; i < 2; ++i) {
    meshes.push_back(vvs::parts::load_part(gen.info().parts[i].description).mesh);
    est[i].camera_T_part = frame.truth.camera_T_part[i];
    est[i].tracked = i == 0;  // part 0 tracked (green), part 1 lost (red)
  }
  vvs::host::OverlayConfig config;
  config.mode = vvs::host::OverlayConfig::Mode::images;
  config.path = dir.path() / "overlay";
  config.every = 2;
  vvs::server::Overlay overlay(config, gl, rig, meshes);
  overlay.draw(1, frame.left, frame.right, est, "frame 1");  // not an every-2nd frame
  overlay.draw(2, frame.left, frame.right, est, "frame 2");
  EXPECT_EQ(overlay.written(), 1);
  const cv::Mat drawn = cv::imread((config.path / "000002.png").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(drawn.cols, rig.left.width + rig.right.width);

  // The silhouette's edge band of each part in the left image.
  vvs::render::PartRenderer r(gl, rig.left, 1);
  for (const auto& m : meshes) r.add_part(m);
  r.render({{0, est[0].camera_T_part}, {1, est[1].camera_T_part}});
  cv::Mat ids;
  r.read_mask(ids);
  const cv::Mat left = drawn(cv::Rect(0, 0, rig.left.width, rig.left.height));
  for (int part = 0; part < 2; ++part) {
    const cv::Mat inside = ids == part + 1;
    cv::Mat grown, shrunk, band;
    cv::dilate(inside, grown, cv::Mat(), {-1, -1}, 2);
    cv::erode(inside, shrunk, cv::Mat(), {-1, -1}, 2);
    band = grown & ~shrunk;
    const cv::Scalar colour = part == 0 ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 0, 255);
    cv::Mat painted;  // pixels close to the outline colour (antialiased lines blend)
    cv::inRange(left, colour - cv::Scalar(40, 40, 40), colour + cv::Scalar(40, 40, 40), painted);
    const int total = cv::countNonZero(painted);
    const int on_edge = cv::countNonZero(painted & band);
    EXPECT_GT(total, 40) << "part " << part;
    EXPECT_EQ(on_edge, total) << "part " << part << ": outline pixels off the silhouette";
  }
}

TEST(StartPose, ObjectMStartsWhereTheHandHoldsIt) {
  vvs::host::VisionConfig config;
  config.m.initial = vvs::host::PartConfig::Initial::hand;
  config.pbvs.base_T_left.translation() = Eigen::Vector3d(0.6, 0, 1.0);
  config.pbvs.base_T_left.linear() = vvs::pbvs::from_rpy({M_PI, 0, M_PI / 2});
  config.pbvs.hand_T_m.translation() = Eigen::Vector3d(0, 0, 0.1);
  Eigen::Isometry3d base_T_hand = Eigen::Isometry3d::Identity();
  base_T_hand.translation() = Eigen::Vector3d(0.55, 0.05, 0.6);
  base_T_hand.linear() = vvs::pbvs::from_rpy({M_PI, 0, 0});  // the tool points down
  const vvs::server::VisionSetup setup;
  const Eigen::Isometry3d left_T_m = vvs::server::initial_pose(config, setup, 0, base_T_hand);
  // The part is 100 mm below the flange: base (0.55, 0.05, 0.5), seen by the camera at
  // (0.6, 0, 1.0) looking down: 0.5 m deep.
  const Eigen::Vector3d in_base = config.pbvs.base_T_left * left_T_m.translation();
  EXPECT_TRUE(in_base.isApprox(Eigen::Vector3d(0.55, 0.05, 0.5), 1e-12)) << in_base.transpose();
  EXPECT_NEAR(left_T_m.translation().z(), 0.5, 1e-12);
  EXPECT_THROW(vvs::server::initial_pose(config, setup, 0, std::nullopt), std::runtime_error);
  config.f.initial = vvs::host::PartConfig::Initial::pose;
  config.f.left_T_part.translation() = Eigen::Vector3d(0.01, 0.02, 0.4);
  EXPECT_TRUE(
      vvs::server::initial_pose(config, setup, 1, std::nullopt).isApprox(config.f.left_T_part));
}

}  // namespace
