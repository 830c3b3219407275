// The vision server's per-frame step on a recorded sequence (written by the
// generator, read back through the configured sequence source), with its
// commands sent over a real loopback link to an endpoint playing the
// controller: what each frame decides, and what the controller receives.
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>

#include "common/clock.hpp"
#include "host/pbvs/taught_pose.hpp"
#include "host/server/controller_link.hpp"
#include "host/server/frame_step.hpp"
#include "host/synth/generator.hpp"
#include "proto/eigen_convert.hpp"
#include "proto/secure_endpoint.hpp"
#include "support/link_fixtures.hpp"

namespace {

namespace fs = std::filesystem;
using vvs::server::FrameRecord;
using vvs::server::FrameStep;
using vvs::server::HoldReason;

constexpr int kFrames = 6;
constexpr double kFps = 25;
constexpr double kGoalOffsetM = 0.004;  // the taught pose, 4 mm along ObjectF's x from frame 0
constexpr double kGain = 0.2;

struct FrameStepTest : ::testing::Test {
  static inline fs::path dir;

  // One static plug/jack sequence for the whole suite, and a pose taught
  // 4 mm away from where ObjectM is.
  static void SetUpTestSuite() {
    char tmpl[] = "/tmp/vvs-frame-step.XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir = tmpl;
    vvs::synth::GeneratorSpec spec;
    spec.calibration = VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml";
    spec.parts_dir = VVS_SOURCE_DIR "/hw/models/parts";
    spec.scene = "plug-jack";
    spec.motion = "static";
    spec.frames = kFrames;
    spec.fps = kFps;
    {
      vvs::render::GlContext ctx{vvs::render::GlContextOptions{}};
      vvs::synth::write_sequence(ctx, spec, dir / "seq");
    }
    const vvs::capture::SequenceReader seq(dir / "seq");
    vvs::capture::FrameTruth truth;
    ASSERT_TRUE(seq.truth(0, truth));
    const auto& left_T_m = truth.camera_T_part[static_cast<std::size_t>(seq.part_index("plug"))];
    const auto& left_T_f = truth.camera_T_part[static_cast<std::size_t>(seq.part_index("jack"))];
    vvs::pbvs::TaughtPose taught;
    taught.object_m = "plug";
    taught.object_f = "jack";
    taught.f_T_m = left_T_f.inverse() * left_T_m;
    taught.f_T_m.translation().x() += kGoalOffsetM;
    taught.taught_at = "2026-12-22T12:00:00Z";
    vvs::pbvs::save_taught_pose(dir / "taught.yaml", taught);
    vvs::proto::SharedKey::generate().save(dir / "link.key");
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }

  // The server's configuration as an integrator writes it; `pbvs_extra` adds
  // keys to the pbvs section.
  vvs::host::VisionConfig config(const std::string& pbvs_extra = "") {
    const fs::path file = dir / "server.yaml";
    std::ofstream out(file);
    out << "link: {bind_port: 40001, peer_address: 127.0.0.1, peer_port: 40002, key_file: "
        << dir / "link.key"
        << "}\n"
        << "calibration: " << dir / "seq/rig.yaml"
        << "\n"
        << "camera_to_base: {position_mm: [600, 0, 1000], rpy_deg: [180, 0, 90]}\n"
        << "cameras: {source: sequence, sequence: " << dir / "seq"
        << ", realtime: false}\n"
        << "parts:\n"
        << "  M: {description: " VVS_SOURCE_DIR
           "/hw/models/parts/plug.yaml, initial: sequence_truth}\n"
        << "  F: {description: " VVS_SOURCE_DIR
           "/hw/models/parts/jack.yaml, initial: sequence_truth}\n"
        << "pbvs: {gain: " << kGain << ", taught_pose: " << dir / "taught.yaml"
        << ", max_step_mm: 5, hand_T_m: {position_mm: [0, 0, 100], rpy_deg: [0, 0, 0]}"
        << pbvs_extra << "}\n";
    out.close();
    return *vvs::host::load_host_config(file).vision;
  }

  // Set-up as `vision-server run` does it, both parts started.
  vvs::server::VisionSetup set_up(const vvs::host::VisionConfig& v) {
    auto setup = vvs::server::set_up(v, true);
    for (int i = 0; i < 2; ++i)
      setup.estimator->start(i, vvs::server::initial_pose(v, setup, i, std::nullopt));
    return setup;
  }

  static bool next(vvs::server::VisionSetup& setup, vvs::capture::StereoFrame& frame) {
    return setup.source->read(frame, 2000) == vvs::capture::ReadStatus::frame;
  }

  static constexpr std::int64_t kCycleNs = 40'000'000;  // the virtual clock's frame period
  vvs::VirtualClock clock;
};

// Every frame of a static scene 4 mm from the goal servoes towards it: the
// error is the offset, the step gain x error, T the frame period, and the
// controller receives exactly that step, in sequence, sealed with the key.
TEST_F(FrameStepTest, ServoesEveryFrameTowardsTheGoalAndTheControllerReceivesThatStep) {
  const auto v = config(", max_hand_disagreement_mm: 0");
  auto setup = set_up(v);
  FrameStep step(v, setup, vvs::pbvs::load_taught_pose(v.pbvs.taught_pose), clock, 1.0 / kFps);

  const vvs::proto::SharedKey key = vvs::proto::SharedKey::load(dir / "link.key");
  vvs::proto::SecureEndpoint controller{
      key,
      {vvs::proto::UdpAddress::resolve("127.0.0.1", 0), vvs::proto::PeerRole::controller,
       vvs::proto::PeerRole::host, 1400}};
  vvs::server::ControllerLink link(
      {key, vvs::proto::UdpAddress::resolve("127.0.0.1", 0), controller.local_address(), 1400}, {});

  vvs::capture::StereoFrame frame;
  std::uint64_t sequence = 10;
  int frames = 0;
  while (next(setup, frame)) {
    clock.advance(kCycleNs);
    const FrameRecord& rec = step.step(frame, std::nullopt);
    ++frames;
    ASSERT_EQ(rec.hold, HoldReason::none) << "frame " << frames << ": " << to_string(rec.hold);
    EXPECT_STREQ(rec.mode, "SERVO");
    EXPECT_EQ(rec.sequence_frame, frames - 1);
    const double e = rec.error.head<3>().norm();
    EXPECT_NEAR(e, kGoalOffsetM, 0.0003) << "frame " << frames;
    EXPECT_NEAR(rec.dp.norm(), kGain * e, 0.1 * kGain * e) << "frame " << frames;
    EXPECT_FALSE(rec.settled);
    for (const auto& t : rec.truth_error) {
      ASSERT_TRUE(t.has_value());
      EXPECT_LT(t->translation_m.norm(), 0.0003);
    }
    // The first frame has no cycle yet: T is the nominal period; then the clock's.
    EXPECT_NEAR(rec.cycle_s, frames == 1 ? 1.0 / kFps : kCycleNs * 1e-9, 1e-9);

    link.send(step.command(++sequence));
    vvs::proto::SecureEndpoint::Received in;
    ASSERT_TRUE(controller.receive(2000, in));
    const auto& c = in.envelope.command();
    EXPECT_EQ(c.sequence(), sequence);
    EXPECT_EQ(c.mode(), vvs::v1::COMMAND_MODE_SERVO);
    EXPECT_EQ(c.capture_time_ns(), frame.capture_time_ns());
    EXPECT_DOUBLE_EQ(c.image_cycle_s(), rec.cycle_s);
    EXPECT_TRUE(vvs::proto::to_eigen(c.delta_position_m()).isApprox(rec.dp));
    EXPECT_TRUE(vvs::proto::to_eigen(c.delta_rotation_rad()).isApprox(rec.dw, 1e-12) ||
                rec.dw.norm() < 1e-12);
    EXPECT_TRUE(c.quality().tracking());
    EXPECT_GT(c.quality().iterations(), 0u);
  }
  EXPECT_EQ(frames, kFrames);
  const auto& t = step.tally();
  EXPECT_EQ(t.frames, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(t.servo, static_cast<std::uint64_t>(kFrames));
  EXPECT_TRUE(t.holds.empty());
  // Six steps of 0.2 x 4 mm, all along the same direction.
  EXPECT_NEAR(t.commanded.norm(), kFrames * kGain * kGoalOffsetM,
              0.1 * kFrames * kGain * kGoalOffsetM);
  // T's median counts measured cycles only: not the first frame's nominal one.
  EXPECT_EQ(t.cycle_ms.size(), static_cast<std::size_t>(kFrames - 1));
}

// A black pair loses both parts: HOLD with no displacement; a missing pair
// holds as camera lost, and T restarts from its last value, not from the gap.
TEST_F(FrameStepTest, HoldsWithoutMotionWhenThePartsOrTheCameraAreLost) {
  const auto v = config(", max_hand_disagreement_mm: 0");
  auto setup = set_up(v);
  FrameStep step(v, setup, vvs::pbvs::load_taught_pose(v.pbvs.taught_pose), clock, 1.0 / kFps);
  vvs::capture::StereoFrame frame;
  ASSERT_TRUE(next(setup, frame));
  clock.advance(kCycleNs);
  ASSERT_EQ(step.step(frame, std::nullopt).hold, HoldReason::none);
  ASSERT_TRUE(next(setup, frame));
  clock.advance(kCycleNs);
  ASSERT_EQ(step.step(frame, std::nullopt).hold, HoldReason::none);
  const double cycle_s = step.image_cycle_s();

  step.camera_gap();
  clock.advance(20 * kCycleNs);  // the camera was away for 0.8 s
  EXPECT_DOUBLE_EQ(step.image_cycle_s(), cycle_s);

  ASSERT_TRUE(next(setup, frame));
  frame.left.setTo(0);
  frame.right.setTo(0);
  const FrameRecord& rec = step.step(frame, std::nullopt);
  EXPECT_EQ(rec.hold, HoldReason::lost_m);
  EXPECT_STREQ(rec.mode, "HOLD");
  EXPECT_EQ(rec.dp, Eigen::Vector3d::Zero());
  // The first frame after the gap starts the cycle average again: T is the last one.
  EXPECT_NEAR(rec.cycle_s, cycle_s, 1e-9);
  const auto c = step.command(7).command();
  EXPECT_EQ(c.mode(), vvs::v1::COMMAND_MODE_HOLD);
  EXPECT_EQ(vvs::proto::to_eigen(c.delta_position_m()), Eigen::Vector3d::Zero());
  EXPECT_FALSE(c.quality().tracking());

  const auto& t = step.tally();
  EXPECT_EQ(t.frames, 3u);
  EXPECT_EQ(t.servo, 2u);
  EXPECT_EQ(t.camera_timeouts, 1u);
  EXPECT_EQ(t.holds.at(HoldReason::camera_lost), 1u);
  EXPECT_EQ(t.holds.at(HoldReason::lost_m), 1u);
}

// ObjectM is in the hand: an estimate that stays put while the reported hand
// moves 10 mm is not servoed on (the tolerance is 5 mm).
TEST_F(FrameStepTest, HoldsWhenObjectMDoesNotMoveAsTheHandHoldingItMoves) {
  const auto v = config(", max_hand_disagreement_mm: 5");
  auto setup = set_up(v);
  FrameStep step(v, setup, vvs::pbvs::load_taught_pose(v.pbvs.taught_pose), clock, 1.0 / kFps);
  Eigen::Isometry3d hand = Eigen::Isometry3d::Identity();
  hand.translation() = Eigen::Vector3d(0.6, 0.0, 0.4);
  vvs::capture::StereoFrame frame;
  ASSERT_TRUE(next(setup, frame));
  clock.advance(kCycleNs);
  const FrameRecord& first = step.step(frame, hand);
  EXPECT_EQ(first.hold, HoldReason::none);
  ASSERT_TRUE(first.hand_disagreement_m.has_value());
  EXPECT_EQ(*first.hand_disagreement_m, 0.0);  // the reference

  ASSERT_TRUE(next(setup, frame));
  clock.advance(kCycleNs);
  hand.translation().y() += 0.010;
  const FrameRecord& second = step.step(frame, hand);
  EXPECT_EQ(second.hold, HoldReason::hand_disagrees);
  EXPECT_NEAR(*second.hand_disagreement_m, 0.010, 0.0005);
  EXPECT_EQ(step.command(2).command().mode(), vvs::v1::COMMAND_MODE_HOLD);
}

// --until-settled: the mean error of the last N SERVO frames decides, at a
// tolerance the 4 mm offset is within (here 5 mm).
TEST_F(FrameStepTest, SettlesOnTheMeanErrorOfTheLastServoFrames) {
  const auto v = config(", max_hand_disagreement_mm: 0, settle_mm: 5, settle_deg: 1");
  auto setup = set_up(v);
  FrameStep step(v, setup, vvs::pbvs::load_taught_pose(v.pbvs.taught_pose), clock, 1.0 / kFps, 3);
  vvs::capture::StereoFrame frame;
  for (int k = 1; k <= 3; ++k) {
    ASSERT_TRUE(next(setup, frame));
    clock.advance(kCycleNs);
    EXPECT_TRUE(step.step(frame, std::nullopt).settled);
    EXPECT_EQ(step.settled(), k == 3) << "after " << k << " frames";
  }
  EXPECT_EQ(step.tally().settled_run, 3);
}

}  // namespace
