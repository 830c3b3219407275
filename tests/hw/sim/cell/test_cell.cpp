#include <numbers>

#include <gtest/gtest.h>

#include "common/config_reader.hpp"
#include "common/units.hpp"
#include "controller/kinematics/forward_kinematics.hpp"
#include "host/estimate/estimator_config.hpp"
#include "host/pbvs/pbvs_law.hpp"
#include "host/synth/stereo_scene.hpp"
#include "hw/sim/cell/cell_cameras.hpp"
#include "hw/sim/cell/cell_config.hpp"
#include "hw/sim/cell/cell_script.hpp"
#include "support/temp_dir.hpp"

namespace {

const char* const kCell = VVS_SOURCE_DIR "/hw/models/cells/paper-cell.yaml";

bool in_view(const vvs::camera::Intrinsics& c, const Eigen::Vector3d& p, double margin) {
  if (p.z() <= 0) return false;
  const Eigen::Vector2d uv = c.project(p);
  return uv.x() > margin && uv.y() > margin && uv.x() < c.width - margin &&
         uv.y() < c.height - margin;
}

vvs::kin::Joints joints(const std::array<double, 7>& q) {
  vvs::kin::Joints j;
  for (int i = 0; i < 7; ++i) j[i] = q[static_cast<std::size_t>(i)];
  return j;
}

TEST(CellLayout, BothPartsAreInViewOfBothCamerasAtTheStartAndTheGoal) {
  const auto cell = vvs::cell::load_cell_config(kCell);
  const auto robot = vvs::kin::load_robot(cell.robot);
  const auto rig = vvs::camera::load_stereo_calibration(cell.stereo);
  ASSERT_TRUE(cell.start_m_in_f.has_value());
  const vvs::kin::Joints q = joints(vvs::cell::start_joints(cell, robot));
  ASSERT_TRUE(robot.within_limits(q));
  // The arm starts with the plug where start_m_in_f says.
  const Eigen::Isometry3d base_T_m = vvs::kin::fk_tool(robot, q) * cell.hand_T_m;
  EXPECT_TRUE((cell.base_T_f.inverse() * base_T_m).isApprox(*cell.start_m_in_f, 1e-9));
  const Eigen::Isometry3d table1_goal(Eigen::Translation3d(0.01, 0.01, 0.01));
  const Eigen::Isometry3d left_T_f = cell.base_T_left.inverse() * cell.base_T_f;
  const Eigen::Isometry3d at_start = cell.base_T_left.inverse() * base_T_m;
  const Eigen::Isometry3d at_goal = left_T_f * table1_goal;
  for (const auto& x : {at_start, at_goal, left_T_f}) {
    EXPECT_TRUE(in_view(rig.left, x.translation(), 60)) << x.translation().transpose();
    EXPECT_TRUE(in_view(rig.right, rig.right_T_left * x.translation(), 60));
    EXPECT_NEAR(x.translation().z(), 0.5, 0.05) << "the paper's working distance";
  }
  // The socket axis faces both cameras from the side (35-45 deg): the plug on
  // it is seen along its length, not end-on.
  const Eigen::Vector3d axis = left_T_f.linear().col(2);
  const Eigen::Vector3d to_left = -left_T_f.translation().normalized();
  const Eigen::Vector3d to_right =
      (rig.right_T_left.inverse().translation() - left_T_f.translation()).normalized();
  for (const auto& v : {to_left, to_right}) {
    const double angle = std::acos(axis.dot(v)) / vvs::kRadPerDeg;
    EXPECT_GT(angle, 30);
    EXPECT_LT(angle, 50);
  }
  // The camera looks down on the cell from above the parts.
  EXPECT_GT(cell.base_T_left.translation().z(), cell.base_T_f.translation().z() + 0.3);
  EXPECT_LT((cell.base_T_left.linear() * Eigen::Vector3d::UnitZ()).z(), -0.5);
}

// The cameras see the cell under its own lamp, well away from their line of
// sight, with highlights: not what the estimators' renderer assumes.
TEST(CellLayout, TheCellIsLitByItsOwnLampNotAHeadlight) {
  const auto cell = vvs::cell::load_cell_config(kCell);
  const Eigen::Vector3d l = cell.shading.light_direction;
  ASSERT_NEAR(l.norm(), 1.0, 1e-9);
  const Eigen::Vector3d to_parts =
      (cell.base_T_left.inverse() * cell.base_T_f).translation().normalized();
  const double angle = std::acos(l.dot(-to_parts)) * 180 / M_PI;
  EXPECT_GT(angle, 25) << "the lamp is near the cameras";
  EXPECT_GT(cell.shading.specular, 0);
}

TEST(CellLayout, AStartTheArmCannotReachIsRefusedByName) {
  auto cell = vvs::cell::load_cell_config(kCell);
  const auto robot = vvs::kin::load_robot(cell.robot);
  cell.start_m_in_f = Eigen::Isometry3d(Eigen::Translation3d(0, 0, 1.5));
  try {
    vvs::cell::start_joints(cell, robot);
    FAIL() << "a start 1.5 m beyond the jack was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("start_m_in_f"), std::string::npos) << e.what();
  }
  cell.start_m_in_f.reset();
  const auto q = vvs::cell::start_joints(cell, robot);
  EXPECT_EQ(q, cell.start_joints_rad) << "without start_m_in_f the start joints are taken as given";
}

TEST(CellLayout, ObjectFFollowsItsPathInTheLeftCameraFrame) {
  auto cell = vvs::cell::load_cell_config(kCell);
  cell.motion = "table2";
  cell.shared_memory = "/vvs-test-cell-path";
  vvs::render::GlContext gl;
  const auto robot = vvs::kin::load_robot(cell.robot);
  vvs::cell::CellCameras cams(cell, robot, gl);
  const vvs::cell::CameraEffects none;
  const Eigen::Isometry3d start = cams.object_f(0, none);
  const Eigen::Isometry3d end = cams.object_f(100, none);  // the path ends at 14 s and stays
  EXPECT_TRUE((end.translation() - start.translation())
                  .isApprox(Eigen::Vector3d(-0.125, -0.152, -0.066), 1e-9));
  EXPECT_TRUE(start.isApprox(cell.base_T_left.inverse() * cell.base_T_f, 1e-12));
  vvs::cell::CameraEffects leave;
  leave.motion = "leave-view";
  leave.motion_start_s = 10;
  EXPECT_TRUE(cams.object_f(10, leave).isApprox(start, 1e-12)) << "the new path starts at rest";
  EXPECT_GT((cams.object_f(11.5, leave).translation() - start.translation()).norm(), 0.3);
}

TEST(CellCameras, PublishesWhatTheArmHoldsWithItsTruth) {
  auto cell = vvs::cell::load_cell_config(kCell);
  cell.shared_memory = "/vvs-test-cell-shoot";
  cell.supersample = 1;
  vvs::render::GlContext gl;
  const auto robot = vvs::kin::load_robot(cell.robot);
  vvs::cell::CellCameras cams(cell, robot, gl);
  auto reader = vvs::proto::ShmFrameReader::open(cell.shared_memory);
  vvs::proto::ShmFrame f;
  std::array<double, 7> q = vvs::cell::start_joints(cell, robot);
  q[0] += 2 * vvs::kRadPerDeg;
  const vvs::cell::CellTruth truth = cams.shoot(q, 0.0, {});
  ASSERT_EQ(reader.wait_next(1000, f), vvs::proto::ShmReadStatus::frame);
  EXPECT_EQ(f.index, truth.frame);
  EXPECT_EQ(f.capture_ns[0], truth.capture_ns);
  EXPECT_TRUE(truth.left_T_m.isApprox(
      cell.base_T_left.inverse() * vvs::kin::fk_tool(robot, joints(q)) * cell.hand_T_m, 1e-12));
  // The plug is drawn where its truth projects: the pixels there differ from the
  // same view with the arm elsewhere (the plug moved out of the way).
  const cv::Mat with(f.height, f.width, CV_8UC1, const_cast<std::uint8_t*>(f.left()), f.stride);
  const cv::Mat first = with.clone();
  std::array<double, 7> away = q;
  away[0] += 25 * vvs::kRadPerDeg;
  cams.shoot(away, 0.04, {});
  ASSERT_EQ(reader.wait_next(1000, f), vvs::proto::ShmReadStatus::frame);
  const cv::Mat second(f.height, f.width, CV_8UC1, const_cast<std::uint8_t*>(f.left()), f.stride);
  const Eigen::Vector2d uv = cams.rig().left.project(truth.left_T_m.translation());
  const cv::Rect around(static_cast<int>(uv.x()) - 8, static_cast<int>(uv.y()) - 8, 16, 16);
  EXPECT_GT(cv::norm(first(around), second(around), cv::NORM_L1) / 256, 10.0)
      << "the plug is not where its truth says";
}

// Table I's last step: the plug at the goal, 10 mm over the jack, where its
// silhouette runs along the jack's. Both parts tracked by ours from the truth
// in `frames` pictures at rest: the mean error of the plug's pose relative to
// the jack (what the servo regulates) after the first `skip`.
struct GoalHold {
  Eigen::Vector3d mean_mm = Eigen::Vector3d::Zero(), mean_deg = Eigen::Vector3d::Zero();
};

// The cameras under the cell's own lamp (`lamp`), or under the estimator's own
// lighting model (a headlight).
GoalHold hold_at_goal(vvs::render::GlContext& gl, double noise, std::uint64_t seed, int frames,
                      int skip, bool lamp = true) {
  const auto cell = vvs::cell::load_cell_config(kCell);
  const auto rig = vvs::camera::load_stereo_calibration(cell.stereo);
  vvs::synth::SceneLook look;
  look.supersample = cell.supersample;
  look.noise_left = look.noise_right = noise;
  look.seed = seed;
  if (lamp) {
    look.shading = cell.shading;
    look.untextured = cell.untextured;
  }
  vvs::synth::StereoScene scene(gl, rig, look);
  const std::vector<vvs::parts::Mesh> meshes{vvs::parts::load_part(cell.object_m).mesh,
                                             vvs::parts::load_part(cell.object_f).mesh};
  for (const auto& m : meshes) scene.add_part(m);
  const Eigen::Isometry3d goal(Eigen::Translation3d(0.01, 0.01, 0.01));
  const Eigen::Isometry3d left_T_f = cell.base_T_left.inverse() * cell.base_T_f;
  const Eigen::Isometry3d left_T_m = left_T_f * goal;
  auto est = vvs::estimate::make_estimator(
      vvs::estimate::estimator_config("ours",
                                      {"template_supersample=" + std::to_string(cell.supersample)}),
      gl, rig, meshes);
  est->start(0, left_T_m);
  est->start(1, left_T_f);
  cv::Mat left, right;
  std::vector<vvs::estimate::PartEstimate> out;
  GoalHold h;
  for (int k = 0; k < frames; ++k) {
    scene.render({left_T_m, left_T_f}, std::nullopt, 1, 0, static_cast<std::uint64_t>(k), left,
                 right);
    est->track(left, right, out);
    EXPECT_TRUE(out[0].tracked && out[1].tracked) << "frame " << k;
    const Eigen::Isometry3d err =
        goal.inverse() * out[1].camera_T_part.inverse() * out[0].camera_T_part;
    if (k < skip) continue;
    h.mean_mm += err.translation() * 1e3 / (frames - skip);
    h.mean_deg += vvs::pbvs::rotation_vector(err.linear()) / vvs::kRadPerDeg / (frames - skip);
  }
  return h;
}

// Noise-free and under its own lighting model, ours holds it well inside
// Table I's 0.05 deg. When the template guessed its silhouette pixels' share
// of the bright jack from their neighbours, the mean was (0.017, 0.030,
// -0.012) deg: most of the error budget.
TEST(TableOneGoal, OursHoldsThePlugOverTheJackWithoutBias) {
  vvs::render::GlContext gl;
  const GoalHold h = hold_at_goal(gl, 0, 1, 24, 6, false);
  EXPECT_LT(h.mean_mm.cwiseAbs().maxCoeff(), 0.02) << h.mean_mm.transpose();
  EXPECT_LT(h.mean_deg.cwiseAbs().maxCoeff(), 0.01) << h.mean_deg.transpose();
}

// Under the cell's lamp (not the model's headlight), noise-free: the learned
// appearance leaves a bias at rest of about 0.03 mm / 0.07 deg (over 18 frames
// at one pose: more than Table I's 0.05 deg; without it the parts are not
// tracked at all). The closed loop does better (docs/benchmarks.md).
TEST(TableOneGoal, OursHoldsThePlugOverTheJackUnderTheCellsLamp) {
  vvs::render::GlContext gl;
  const GoalHold h = hold_at_goal(gl, 0, 1, 24, 6);
  EXPECT_LT(h.mean_mm.cwiseAbs().maxCoeff(), 0.05) << h.mean_mm.transpose();
  EXPECT_LT(h.mean_deg.cwiseAbs().maxCoeff(), 0.09) << h.mean_deg.transpose();
}

// With the cameras' noise (cell-sim's 2 grey levels), whatever its draw, the
// mean at rest stays within Table I's target under the estimator's own
// lighting model (four draws: within 0.006 mm and 0.031 deg). Under the cell's
// lamp it does not quite: up to 0.076 deg over 25 frames at rest (one axis,
// one draw), the template re-rendered at a noisy pose and the appearance
// learned from noisy pixels both leaving a bias the servo cannot remove; the
// bound here is what is reached, Table I's 0.05 deg is not.
TEST(TableOneGoal, OursHoldsThePlugOverTheJackUnderNoise) {
  vvs::render::GlContext gl;
  for (bool lamp : {false, true}) {
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      const GoalHold h = hold_at_goal(gl, 2, seed, 40, 15, lamp);
      EXPECT_LT(h.mean_mm.cwiseAbs().maxCoeff(), 0.1)
          << (lamp ? "lamp" : "headlight") << ", seed " << seed << ": " << h.mean_mm.transpose();
      EXPECT_LT(h.mean_deg.cwiseAbs().maxCoeff(), lamp ? 0.09 : 0.05)
          << (lamp ? "lamp" : "headlight") << ", seed " << seed << ": " << h.mean_deg.transpose();
    }
  }
}

TEST(CellScript, EventsAreSplitSortedAndCheckedByName) {
  vvs::test::TempDir dir;
  const auto script = vvs::cell::load_cell_script(dir.write("s.yaml", R"(
events:
  - {at_s: 3.0, camera_dropout_ms: 800}
  - {at_s: 2.0, drive_fault: {joint: 5, code: "0x7305"}}
  - {at_s: 1.0, occlusion_ms: 500}
  - {at_s: 0.5, drive_silent: {joint: 3}}
  - {at_s: 4.0, object_f_motion: leave-view}
)"));
  ASSERT_EQ(script.drive.size(), 2u);
  ASSERT_EQ(script.camera.size(), 3u);
  EXPECT_EQ(script.drive[0].kind, vvs::cell::CellEvent::Kind::drive_silent);
  EXPECT_EQ(script.drive[0].joint, 2);
  EXPECT_EQ(script.drive[1].code, 0x7305);
  EXPECT_EQ(script.drive[1].joint, 4);
  EXPECT_DOUBLE_EQ(script.camera[0].duration_s, 0.5);
  EXPECT_EQ(script.camera[2].motion, "leave-view");
  auto events = script.camera;
  EXPECT_EQ(vvs::cell::next_due(events, 0.9), nullptr);
  EXPECT_EQ(vvs::cell::next_due(events, 3.5)->kind, vvs::cell::CellEvent::Kind::occlusion);
  EXPECT_EQ(vvs::cell::next_due(events, 3.5)->kind, vvs::cell::CellEvent::Kind::camera_dropout);
  EXPECT_EQ(vvs::cell::next_due(events, 3.5), nullptr);

  const struct {
    const char* text;
    const char* expected;
  } bad[] = {
      {"events:\n  - {at_s: 1, drive_fault: {joint: 5, code: \"7305\"}}\n", "drive_fault.code"},
      {"events:\n  - {at_s: 1, drive_fault: {joint: 8, code: \"0x7305\"}}\n", "joint"},
      {"events:\n  - {at_s: 1, occlusion_ms: 10, camera_dropout_ms: 5}\n", "exactly one of"},
      {"events:\n  - {at_s: 1, object_f_motion: wander}\n", "object_f_motion"},
      {"events:\n  - {at_s: 1, teleport: 3}\n", "teleport"},
  };
  for (const auto& b : bad) {
    try {
      vvs::cell::load_cell_script(dir.write("bad.yaml", b.text));
      ADD_FAILURE() << "accepted: " << b.text;
    } catch (const vvs::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(b.expected), std::string::npos) << e.what();
    }
  }
}

}  // namespace
