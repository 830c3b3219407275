#include <cmath>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "common/config_reader.hpp"
#include "host/server/host_config.hpp"
#include "support/link_fixtures.hpp"
#include "support/temp_dir.hpp"

namespace {

TEST(HostConfig, ShippedExampleIsValid) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path());
  const auto copy = dir.path() / "vision-server.yaml";
  std::filesystem::copy_file(VVS_SOURCE_DIR "/bringup/config/vision-server.yaml", copy);
  const auto c = vvs::host::load_host_config(copy);
  ASSERT_TRUE(c.test_stream.has_value());
  EXPECT_GT(c.test_stream->commands, 0);
}

TEST(HostConfig, TestStreamInSIUnits) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path(), "k");
  const auto c = vvs::host::load_host_config(dir.write("host.yaml", R"(
link: {bind_port: 47002, peer_port: 47001, key_file: k}
test_stream: {commands: 5, cycle_ms: 10, jitter_percent: 50, step_mm: [1, 2, 3], step_deg: [0, 0, 1]}
)"));
  ASSERT_TRUE(c.test_stream);
  EXPECT_DOUBLE_EQ(c.test_stream->cycle_s, 0.010);
  EXPECT_DOUBLE_EQ(c.test_stream->jitter, 0.5);
  EXPECT_DOUBLE_EQ(c.test_stream->step_m[2], 0.003);
  EXPECT_NEAR(c.test_stream->step_rad[2], M_PI / 180, 1e-12);
  EXPECT_DOUBLE_EQ(c.test_stream->ack_timeout_s, 2.0);
}

TEST(HostConfig, ErrorsNameKeyAndRange) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path(), "k");
  try {
    vvs::host::load_host_config(dir.write("host.yaml", R"(
link: {bind_port: 47002, peer_port: 47001, key_file: k}
test_stream: {commands: 5, cycle_ms: 10, jitter_percent: 95, step_mm: [1, 2, 3], step_deg: [0, 0, 1]}
)"));
    FAIL() << "accepted 95 % jitter";
  } catch (const vvs::ConfigError& e) {
    const std::string s = e.what();
    EXPECT_NE(s.find("host.yaml: test_stream.jitter_percent: expected a number in [0, 90], got 95"),
              std::string::npos)
        << s;
  }
}

}  // namespace

namespace {

constexpr const char* kPipeline = R"(
link: {bind_port: 47002, peer_port: 47001, key_file: k}
calibration: rig.yaml
camera_to_base: {position_mm: [600, 0, 1000], rpy_deg: [180, 0, 90]}
cameras: {source: sequence, sequence: seq, timeout_ms: 500, frames: 20}
parts:
  M: {description: plug.yaml, initial: sequence_truth}
  F: {description: jack.yaml, initial: pose, position_mm: [20, 10, 500], rpy_deg: [0, 90, 0]}
estimator: {method: paper-wls, settings: {eta_t: 1e-9, max_iterations: 5}}
pbvs:
  gain: 0.25
  orientation_error: paper
  taught_pose: taught.yaml
  hand_T_m: {position_mm: [0, 0, 100], rpy_deg: [0, 0, 0]}
  max_step_mm: 2
  max_rotation_std_deg: 0.2
overlay: {mode: video, path: out.avi, every: 3}
telemetry: {frames_csv: frames.csv}
)";

TEST(HostConfig, CameraPipelineInSIUnits) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path(), "k");
  const auto c = vvs::host::load_host_config(dir.write("host.yaml", kPipeline));
  ASSERT_TRUE(c.vision);
  const auto& v = *c.vision;
  EXPECT_EQ(v.calibration, dir.path() / "rig.yaml");
  EXPECT_EQ(v.cameras.kind, vvs::host::CameraConfig::Kind::sequence);
  EXPECT_EQ(v.cameras.sequence, dir.path() / "seq");
  EXPECT_DOUBLE_EQ(v.cameras.timeout_s, 0.5);
  EXPECT_EQ(v.cameras.frames, 20);
  EXPECT_EQ(v.m.initial, vvs::host::PartConfig::Initial::sequence_truth);
  EXPECT_EQ(v.f.initial, vvs::host::PartConfig::Initial::pose);
  EXPECT_TRUE(v.f.left_T_part.translation().isApprox(Eigen::Vector3d(0.02, 0.01, 0.5)));
  EXPECT_TRUE((v.f.left_T_part.linear() * Eigen::Vector3d::UnitX())
                  .isApprox(-Eigen::Vector3d::UnitZ(), 1e-12))
      << "pitch 90°: x turns onto -z";
  EXPECT_EQ(v.estimator.method, "paper-wls");
  EXPECT_EQ(v.estimator.paper.mode, "wls");
  EXPECT_EQ(v.estimator.paper.eta_t, 1e-9);
  EXPECT_EQ(v.estimator.paper.max_iterations, 5);
  EXPECT_DOUBLE_EQ(v.pbvs.law.gain, 0.25);
  EXPECT_DOUBLE_EQ(v.pbvs.law.fine_gain, 0.0);       // the fine approach is off unless asked for
  EXPECT_DOUBLE_EQ(v.pbvs.feed_forward_tau_s, 0.0);  // so is the feed-forward
  EXPECT_EQ(v.pbvs.law.orientation, vvs::pbvs::OrientationError::paper);
  EXPECT_DOUBLE_EQ(v.pbvs.max_step_m, 0.002);
  // T's limits default to the controller's defaults, computed as it does.
  EXPECT_EQ(v.pbvs.min_image_cycle_s, 1.0 * 1e-3);
  EXPECT_EQ(v.pbvs.max_image_cycle_s, 200.0 * 1e-3);
  EXPECT_NEAR(v.pbvs.max_rotation_std_rad, 0.2 * M_PI / 180, 1e-15);
  EXPECT_NEAR(v.pbvs.hand_T_m.translation().z(), 0.1, 1e-15);
  // R_L maps base-frame vectors into Σ_L: the camera's z (down) is the base's -z.
  EXPECT_TRUE(
      (v.pbvs.law.base_to_left * Eigen::Vector3d(0, 0, -1)).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_EQ(v.overlay.mode, vvs::host::OverlayConfig::Mode::video);
  EXPECT_EQ(v.overlay.every, 3);
  EXPECT_EQ(v.frames_csv, dir.path() / "frames.csv");
  EXPECT_TRUE(v.controller_csv.empty());
}

TEST(HostConfig, ShippedCameraExampleIsValid) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path());
  // The example's relative paths point into the source tree: read it where it is,
  // with the key file beside a copy of its text.
  std::ifstream in(VVS_SOURCE_DIR "/bringup/config/vision-server-cameras.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string root = VVS_SOURCE_DIR;
  const std::string rel = "../../hw/";
  for (auto at = text.find(rel); at != std::string::npos; at = text.find(rel))
    text.replace(at, rel.size(), root + "/hw/");
  const auto c = vvs::host::load_host_config(dir.write("vision-server-cameras.yaml", text));
  ASSERT_TRUE(c.vision);
  EXPECT_EQ(c.vision->cameras.kind, vvs::host::CameraConfig::Kind::video);
  EXPECT_EQ(c.vision->cameras.left, "/dev/video0");
  EXPECT_EQ(c.vision->m.initial, vvs::host::PartConfig::Initial::hand);
}

// Each broken variant must be refused with the dotted key and the reason.
TEST(HostConfig, CameraPipelineErrorsNameTheKey) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path(), "k");
  const std::string base = kPipeline;
  const auto variant = [&](const std::string& from, const std::string& to) {
    std::string t = base;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  const struct {
    std::string text, expected;
  } cases[] = {
      {variant("source: sequence, sequence: seq, timeout_ms: 500, frames: 20",
               "source: video, left: 0, right: 1"),
       "parts.M.initial: sequence_truth needs cameras.source: sequence"},
      {variant("initial: pose, position_mm", "initial: hand, position_mm"),
       "parts.F.initial: only ObjectM"},
      {variant("max_iterations: 5", "max_iterations: 0"),
       "estimator.settings.max_iterations: expected an integer in [1, 10000]"},
      {variant("max_iterations: 5", "iterations: 5"), "estimator.settings.iterations: unknown key"},
      {variant("method: paper-wls", "method: paper-sgd"), "estimator.method"},
      {variant("gain: 0.25", "gain: 2"), "pbvs.gain: expected a number in [0.001, 1]"},
      {variant("gain: 0.25", "gain: 0.25\n  fine_gain: 0.5"),
       "pbvs.fine_gain: must not exceed gain"},
      {variant("gain: 0.25", "gain: 0.25\n  feed_forward_tau_ms: -5"), "pbvs.feed_forward_tau_ms"},
      {variant("max_step_mm: 2", "max_step_mm: 2\n  step: 1"), "pbvs.step"},
      {variant("max_step_mm: 2", "max_step_mm: 2\n  max_image_cycle_ms: 6000"),
       "pbvs.max_image_cycle_ms: expected a number in [1, 5000]"},
      {variant("max_step_mm: 2", "max_step_mm: 2\n  min_image_cycle_ms: 0.01"),
       "pbvs.min_image_cycle_ms: expected a number in [0.1, 1000]"},
      {variant("max_step_mm: 2",
               "max_step_mm: 2\n  min_image_cycle_ms: 50\n  max_image_cycle_ms: 40"),
       "pbvs.min_image_cycle_ms: must be below pbvs.max_image_cycle_ms"},
      {variant("mode: video, path: out.avi,", "mode: auto,"), "overlay.path: auto needs a path"},
      {variant("timeout_ms: 500", "timeout_ms: 500, max_skew_ms: 4"),
       "cameras.max_skew_ms: applies to source: video (live devices) only"},
      {variant("source: sequence, sequence: seq", "source: shared_memory, shared_memory: /c"),
       "cameras.frames: applies to source: sequence only"},
      {variant("position_mm: [20, 10, 500]", "position_mm: [20, 10, -500]"),
       "parts.F.position_mm: must be in front of the camera"},
      {variant("camera_to_base: {position_mm: [600, 0, 1000], rpy_deg: [180, 0, 90]}\n", ""),
       "camera_to_base"},
  };
  for (const auto& c : cases) {
    try {
      vvs::host::load_host_config(dir.write("host.yaml", c.text));
      ADD_FAILURE() << "accepted; expected: " << c.expected;
    } catch (const vvs::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos) << e.what();
    }
  }
}

}  // namespace

namespace {

TEST(HostConfig, CameraToBaseFromTheHandEyeFile) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path(), "k");
  dir.write("camera_to_base.yaml", R"(# vvs camera-to-base calibration (eye-to-hand)
version: 1
base_T_camL:
  translation_m: [0.6, 0.0, 1.0]
  rotation_wxyz: [0, 1, 0, 0]
)");
  std::string text = kPipeline;
  const std::string inline_pose =
      "camera_to_base: {position_mm: [600, 0, 1000], rpy_deg: [180, 0, 90]}\n";
  text.replace(text.find(inline_pose), inline_pose.size(),
               "camera_to_base_file: camera_to_base.yaml\n");
  const auto c = vvs::host::load_host_config(dir.write("host.yaml", text));
  ASSERT_TRUE(c.vision);
  EXPECT_TRUE(c.vision->pbvs.base_T_left.translation().isApprox(Eigen::Vector3d(0.6, 0, 1.0)));
  EXPECT_TRUE((c.vision->pbvs.law.base_to_left * Eigen::Vector3d(0, 0, -1))
                  .isApprox(Eigen::Vector3d::UnitZ()))
      << "a half turn about x: the camera looks down";
  // Both, or a broken file: refused by name.
  try {
    vvs::host::load_host_config(dir.write(
        "both.yaml", std::string(kPipeline) + "camera_to_base_file: camera_to_base.yaml\n"));
    ADD_FAILURE() << "accepted both";
  } catch (const vvs::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("exactly one of camera_to_base"), std::string::npos)
        << e.what();
  }
  dir.write("camera_to_base.yaml",
            "version: 1\nbase_T_camL: {translation_m: [0, 0, 1], rotation_wxyz: [2, 0, 0, 0]}\n");
  EXPECT_THROW(vvs::host::load_host_config(dir.path() / "host.yaml"), vvs::ConfigError);
}

}  // namespace
