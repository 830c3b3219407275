// Stereo and hand-eye calibration on synthetic board images with known ground
// truth (calib_fixtures.hpp), the files they write read back, and the refusals.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/config_reader.hpp"
#include "common/units.hpp"
#include "host/calib/calib_error.hpp"
#include "host/calib/camera_to_base.hpp"
#include "host/calib/hand_eye.hpp"
#include "host/calib/robot_poses.hpp"
#include "host/calib/stereo_calibrate.hpp"
#include "host/calib/synthetic_views.hpp"
#include "host/calib/view_files.hpp"
#include "support/calib_fixtures.hpp"
#include "support/temp_dir.hpp"

namespace vvs::calib {
namespace {

// Stereo pairs per board. The stereo rotation trades off against the principal
// points, which each view pins down only a little: over eight pose seeds, 15
// pairs left R up to 0.066 deg off, 20 pairs at most 0.041 deg.
constexpr int kStereoPairs = 20;
// Tolerances the stereo calibration must reach from them.
constexpr double kFocalTolerance = 0.005;   // relative, 0.5 %
constexpr double kCentreTolerancePx = 1.0;  // principal point
constexpr double kK1Tolerance = 0.01;       // radial distortion, absolute
constexpr double kRotationToleranceDeg = 0.05;
constexpr double kTranslationToleranceMm = 0.5;
constexpr double kRmsLimitPx = 0.3;
// And the hand-eye calibration from 10 robot poses.
constexpr double kHandEyeToleranceMm = 1.0;
constexpr double kHandEyeToleranceDeg = 0.1;

double angle_deg(const Eigen::Matrix3d& r) {
  return Eigen::AngleAxisd(r).angle() * vvs::kDegPerRad;
}

std::vector<StereoView> rendered_pairs(const std::string& spec, int count, std::uint64_t seed) {
  const Board b = parse_board(spec);
  const auto& rig = test::truth_rig();
  std::vector<StereoView> views;
  const auto poses = stereo_board_poses(b, rig, count, seed);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    StereoView v;
    v.name = "view-" + std::to_string(k);
    v.left = detect_board(b, test::renderer(spec, true).render(poses[k], 2 * k + seed));
    v.right = detect_board(
        b, test::renderer(spec, false).render(rig.right_T_left * poses[k], 2 * k + 1 + seed));
    views.push_back(std::move(v));
  }
  return views;
}

// The calibration from kStereoPairs pairs of one board, computed once.
const StereoResult& stereo(const std::string& spec) {
  static std::map<std::string, StereoResult> cache;
  auto it = cache.find(spec);
  if (it == cache.end())
    it = cache
             .emplace(spec,
                      calibrate_stereo(parse_board(spec), rendered_pairs(spec, kStereoPairs, 5),
                                       cv::Size(640, 480)))
             .first;
  return it->second;
}

void expect_recovers_rig(const std::string& spec) {
  const StereoResult& r = stereo(spec);
  const auto& truth = test::truth_rig();
  const auto& c = r.calibration;
  ASSERT_EQ(r.views.size(), static_cast<std::size_t>(kStereoPairs));

  for (const auto* side : {&c.left, &c.right}) {
    const auto& t = side == &c.left ? truth.left : truth.right;
    const char* name = side == &c.left ? "left" : "right";
    std::printf(
        "%s %s: fx %.3f (%+.4f %%) fy %.3f (%+.4f %%) cx %.3f (%+.3f px) cy %.3f "
        "(%+.3f px) k1 %.5f (%+.5f)\n",
        spec.c_str(), name, side->fx, 100 * (side->fx / t.fx - 1), side->fy,
        100 * (side->fy / t.fy - 1), side->cx, side->cx - t.cx, side->cy, side->cy - t.cy,
        side->distortion[0], side->distortion[0] - t.distortion[0]);
    EXPECT_NEAR(side->fx / t.fx, 1, kFocalTolerance) << name;
    EXPECT_NEAR(side->fy / t.fy, 1, kFocalTolerance) << name;
    EXPECT_NEAR(side->cx, t.cx, kCentreTolerancePx) << name;
    EXPECT_NEAR(side->cy, t.cy, kCentreTolerancePx) << name;
    EXPECT_NEAR(side->distortion[0], t.distortion[0], kK1Tolerance) << name;
  }
  const double rot = angle_deg(c.right_T_left.linear().transpose() * truth.right_T_left.linear());
  const double tr = (c.right_T_left.translation() - truth.right_T_left.translation()).norm() * 1e3;
  std::printf(
      "%s: R off by %.4f deg, T off by %.3f mm (baseline %.2f mm); RMS left %.3f right "
      "%.3f stereo %.3f px\n",
      spec.c_str(), rot, tr, c.baseline_m() * 1e3, r.left_rms_px, r.right_rms_px, r.stereo_rms_px);
  EXPECT_LT(rot, kRotationToleranceDeg);
  EXPECT_LT(tr, kTranslationToleranceMm);
  EXPECT_LT(r.left_rms_px, kRmsLimitPx);
  EXPECT_LT(r.right_rms_px, kRmsLimitPx);
  EXPECT_LT(r.stereo_rms_px, kRmsLimitPx);
  for (const auto& v : r.views) {
    EXPECT_GT(v.points, 8) << v.name;
    EXPECT_LT(v.left_rms_px, 2 * kRmsLimitPx) << v.name;
    EXPECT_LT(v.right_rms_px, 2 * kRmsLimitPx) << v.name;
  }
}

TEST(StereoCalibration, RecoversThePaperRigFromChessboardViews) {
  expect_recovers_rig("chessboard:9x6:25");
}

TEST(StereoCalibration, RecoversThePaperRigFromCharucoViews) {
  expect_recovers_rig("charuco:10x7:25:15:DICT_4X4_50");
}

TEST(StereoCalibration, TheWrittenFileLoadsBackAsTheSameCalibration) {
  const vvs::test::TempDir dir;
  const auto& c = stereo("chessboard:9x6:25").calibration;
  const auto file = dir.path() / "rig.yaml";
  save_stereo_calibration(file, c, {"from a test"});
  const auto back = camera::load_stereo_calibration(file);
  for (const auto* pair : {&back.left, &back.right}) {
    const auto& a = pair == &back.left ? c.left : c.right;
    EXPECT_DOUBLE_EQ(pair->fx, a.fx);
    EXPECT_DOUBLE_EQ(pair->fy, a.fy);
    EXPECT_DOUBLE_EQ(pair->cx, a.cx);
    EXPECT_DOUBLE_EQ(pair->cy, a.cy);
    EXPECT_EQ(pair->width, 640);
    EXPECT_EQ(pair->height, 480);
    ASSERT_EQ(pair->distortion.size(), a.distortion.size());
    for (std::size_t i = 0; i < a.distortion.size(); ++i)
      EXPECT_DOUBLE_EQ(pair->distortion[i], a.distortion[i]);
  }
  EXPECT_TRUE(back.right_T_left.isApprox(c.right_T_left, 1e-12));
  // T is in millimetres in the file, as OpenCV's own stereo calibration writes it.
  cv::FileStorage fs(file.string(), cv::FileStorage::READ);
  cv::Mat T;
  fs["T"] >> T;
  EXPECT_NEAR(cv::norm(T), c.baseline_m() * 1e3, 1e-9);
}

TEST(StereoCalibration, TooFewViewsAreRefusedSayingHowMany) {
  const auto views = rendered_pairs("chessboard:9x6:25", 4, 9);
  try {
    calibrate_stereo(parse_board("chessboard:9x6:25"), views, cv::Size(640, 480));
    FAIL() << "4 views accepted";
  } catch (const CalibError& e) {
    EXPECT_STREQ(e.what(), "left camera: the board was found in 4 of 4 views, need at least 6");
  }
}

// Image folders: pairs matched by name, a view without the board skipped with
// a warning naming the file, an image of another size refused naming it.
TEST(StereoCalibration, ImageFoldersSkipViewsWithoutTheBoardAndRefuseOtherSizes) {
  const vvs::test::TempDir dir;
  const std::string spec = "chessboard:9x6:25";
  const Board b = parse_board(spec);
  std::filesystem::create_directories(dir.path() / "left");
  std::filesystem::create_directories(dir.path() / "right");
  const auto poses = stereo_board_poses(b, test::truth_rig(), 2, 3);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const std::string name = "view-" + std::to_string(k) + ".png";
    cv::imwrite((dir.path() / "left" / name).string(),
                test::renderer(spec, true).render(poses[k], k));
    cv::imwrite((dir.path() / "right" / name).string(),
                test::renderer(spec, false).render(test::truth_rig().right_T_left * poses[k], k));
  }
  cv::imwrite((dir.path() / "left/blank.png").string(), cv::Mat(480, 640, CV_8U, cv::Scalar(90)));
  cv::imwrite((dir.path() / "right/blank.png").string(), cv::Mat(480, 640, CV_8U, cv::Scalar(90)));
  cv::imwrite((dir.path() / "left/lonely.png").string(), cv::Mat(480, 640, CV_8U, cv::Scalar(90)));
  std::vector<std::string> warnings;
  const auto pairs = list_stereo_pairs(dir.path(), warnings);
  ASSERT_EQ(pairs.size(), 3u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("left/lonely.png: no right/lonely.png; skipped"), std::string::npos)
      << warnings[0];
  cv::Size size;
  const auto views = detect_stereo_views(b, pairs, size, warnings);
  EXPECT_EQ(size, cv::Size(640, 480));
  ASSERT_EQ(views.size(), 3u);
  EXPECT_EQ(views[0].name, "blank.png");
  EXPECT_FALSE(views[0].left);
  EXPECT_TRUE(views[1].left && views[1].right && views[2].left && views[2].right);
  ASSERT_EQ(warnings.size(), 3u);
  EXPECT_NE(warnings[1].find("left/blank.png: board not found"), std::string::npos) << warnings[1];
  EXPECT_NE(warnings[2].find("right/blank.png: board not found"), std::string::npos) << warnings[2];
  cv::imwrite((dir.path() / "right/blank.png").string(), cv::Mat(240, 320, CV_8U, cv::Scalar(90)));
  try {
    detect_stereo_views(b, pairs, size, warnings);
    FAIL() << "mixed image sizes accepted";
  } catch (const CalibError& e) {
    EXPECT_NE(std::string(e.what()).find("right/blank.png: 320x240 pixels, but "),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("has 640x480"), std::string::npos) << e.what();
  }
}

// --- hand-eye ---------------------------------------------------------------

std::vector<HandEyeView> rendered_hand_eye(const std::string& spec, const HandEyeScene& s,
                                           double robot_noise_mm, double robot_noise_deg) {
  const Board b = parse_board(spec);
  std::mt19937_64 rng(17);
  std::normal_distribution<double> n(0, 1);
  std::vector<HandEyeView> views;
  for (std::size_t k = 0; k < s.base_T_hand.size(); ++k) {
    std::string why;
    auto d = detect_board(b, test::renderer(spec, true).render(s.camL_T_board[k], 100 + k), &why);
    EXPECT_TRUE(d) << "pose " << k << ": " << why;
    if (!d) continue;
    // The robot reports its pose a little off (repeatability of good arms).
    Eigen::Isometry3d reported = s.base_T_hand[k];
    const double ax = n(rng), ay = n(rng), az = n(rng), tx = n(rng), ty = n(rng), tz = n(rng);
    reported.linear() =
        reported.linear() * Eigen::AngleAxisd(robot_noise_deg / vvs::kDegPerRad,
                                              Eigen::Vector3d(ax, ay, az).normalized())
                                .matrix();
    reported.translation() += Eigen::Vector3d(tx, ty, tz) * robot_noise_mm * 1e-3;
    views.push_back({"pose-" + std::to_string(k), reported, std::move(*d)});
  }
  return views;
}

void expect_recovers_hand_eye(const std::string& spec) {
  const auto& left = test::truth_rig().left;
  const HandEyeScene s = hand_eye_scene(parse_board(spec), left, 10, 21);
  const auto views = rendered_hand_eye(spec, s, 0.05, 0.01);
  ASSERT_EQ(views.size(), 10u);
  HandEyeOptions closed_form;
  closed_form.refine = false;
  for (const bool refined : {false, true}) {
    const HandEyeResult r = calibrate_hand_eye(parse_board(spec), left, views,
                                               refined ? HandEyeOptions{} : closed_form);
    const Eigen::Isometry3d ex = s.base_T_camL.inverse() * r.base_T_camL;
    const Eigen::Isometry3d ez = s.hand_T_board.inverse() * r.hand_T_board;
    std::printf(
        "%s hand-eye (%s): base_T_camL off %.3f mm %.4f deg, hand_T_board off %.3f mm "
        "%.4f deg; %.3f px RMS, loop %.3f mm %.4f deg RMS\n",
        spec.c_str(), refined ? "refined" : "closed form", ex.translation().norm() * 1e3,
        angle_deg(ex.linear()), ez.translation().norm() * 1e3, angle_deg(ez.linear()), r.rms_px,
        r.translation_rms_mm, r.rotation_rms_deg);
    if (!refined) continue;
    EXPECT_LT(ex.translation().norm() * 1e3, kHandEyeToleranceMm);
    EXPECT_LT(angle_deg(ex.linear()), kHandEyeToleranceDeg);
    EXPECT_LT(ez.translation().norm() * 1e3, kHandEyeToleranceMm);
    EXPECT_LT(angle_deg(ez.linear()), kHandEyeToleranceDeg);
    EXPECT_LT(r.rms_px, kRmsLimitPx);
    ASSERT_EQ(r.views.size(), 10u);
    for (const auto& v : r.views) {
      EXPECT_LT(v.rms_px, 2 * kRmsLimitPx) << v.name;
      EXPECT_LT(v.translation_mm, 2 * kHandEyeToleranceMm) << v.name;
    }
  }
}

TEST(HandEyeCalibration, RecoversCameraToBaseAndBoardOnHandFromChessboardViews) {
  expect_recovers_hand_eye("chessboard:9x6:25");
}

TEST(HandEyeCalibration, RecoversCameraToBaseAndBoardOnHandFromCharucoViews) {
  expect_recovers_hand_eye("charuco:10x7:25:15:DICT_4X4_50");
}

// Detections straight from the true projection (no images needed to test the refusals).
std::vector<HandEyeView> projected_views(const Board& b, const HandEyeScene& s) {
  std::vector<int> ids(static_cast<std::size_t>(b.corner_count()));
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  std::vector<HandEyeView> views;
  for (std::size_t k = 0; k < s.base_T_hand.size(); ++k)
    views.push_back({"pose-" + std::to_string(k),
                     s.base_T_hand[k],
                     {ids, project_corners(b, test::truth_rig().left, s.camL_T_board[k], ids)}});
  return views;
}

void expect_refused(const std::function<void()>& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "accepted; expected a refusal saying '" << part << "'";
  } catch (const CalibError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(HandEyeCalibration, RotationsAllAboutOneAxisAreRefused) {
  const Board b = parse_board("chessboard:9x6:25");
  const HandEyeScene s = hand_eye_scene(b, test::truth_rig().left, 10, 4, true);
  expect_refused([&] { check_hand_eye_motion(s.base_T_hand); },
                 "degenerate motion: the rotations between poses are all about one axis");
  expect_refused([&] { calibrate_hand_eye(b, test::truth_rig().left, projected_views(b, s)); },
                 "tilt the board about a second axis");
  // ... and the axis it names is the hand's z axis, about which the scene turns.
  try {
    check_hand_eye_motion(s.base_T_hand);
  } catch (const CalibError& e) {
    const std::string m = e.what();
    const auto at = m.find("hand frame [");
    ASSERT_NE(at, std::string::npos) << m;
    double x = 0, y = 0, z = 0;
    ASSERT_EQ(std::sscanf(m.c_str() + at, "hand frame [%lf, %lf, %lf]", &x, &y, &z), 3) << m;
    EXPECT_GT(std::abs(z), 0.99) << m;
  }
}

TEST(HandEyeCalibration, TooFewOrBarelyRotatedPosesAreRefused) {
  const Board b = parse_board("chessboard:9x6:25");
  const HandEyeScene s = hand_eye_scene(b, test::truth_rig().left, 10, 4);
  std::vector<Eigen::Isometry3d> three(s.base_T_hand.begin(), s.base_T_hand.begin() + 3);
  expect_refused([&] { check_hand_eye_motion(three); }, "3 usable poses, need at least 4");
  std::vector<Eigen::Isometry3d> shifted(6, s.base_T_hand[0]);
  for (std::size_t k = 0; k < shifted.size(); ++k)
    shifted[k].translation() += Eigen::Vector3d(0.01 * static_cast<double>(k), 0, 0);
  expect_refused([&] { check_hand_eye_motion(shifted); }, "the hand hardly rotates");
  HandEyeOptions lax;
  lax.min_views = 0;  // never below the three the closed form needs
  expect_refused([&] { check_hand_eye_motion({s.base_T_hand[0]}, lax); },
                 "1 usable poses, need at least 3");
  HandEyeOptions exact;
  exact.robot_translation_mm = 0;
  expect_refused(
      [&] { calibrate_hand_eye(b, test::truth_rig().left, projected_views(b, s), exact); },
      "the robot accuracy must be positive");
  // The same scene with good motion passes.
  EXPECT_NO_THROW(check_hand_eye_motion(s.base_T_hand));
}

// --- files ------------------------------------------------------------------

TEST(RobotPoses, RoundTripAndStrictRows) {
  const vvs::test::TempDir dir;
  const HandEyeScene s =
      hand_eye_scene(parse_board("chessboard:9x6:25"), test::truth_rig().left, 3, 8);
  std::vector<RobotPose> poses;
  for (std::size_t k = 0; k < s.base_T_hand.size(); ++k)
    poses.push_back({"pose-" + std::to_string(k) + ".png", s.base_T_hand[k], 0});
  save_robot_poses(dir.path() / "poses.csv", poses);
  const auto back = load_robot_poses(dir.path() / "poses.csv");
  ASSERT_EQ(back.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(back[k].image, poses[k].image);
    EXPECT_TRUE(back[k].base_T_hand.isApprox(poses[k].base_T_hand, 1e-9));
  }
  const std::string header = "image,x_mm,y_mm,z_mm,qw,qx,qy,qz\n";
  const auto refused = [&](const std::string& text, const std::string& part) {
    const auto f = dir.write("bad.csv", text);
    expect_refused([&] { load_robot_poses(f); }, part);
  };
  refused("image,x,y,z,qw,qx,qy,qz\n", "bad.csv:1: expected the header");
  refused(header + "a.png,1,2,3,1,0,0\n", "bad.csv:2: expected 8 comma-separated fields");
  refused("# comment\n" + header + "a.png,1,2,x3,1,0,0,0\n",
          "bad.csv:3: z_mm: 'x3' is not a finite");
  refused(header + "a.png,1,2,3,0.5,0,0,0\n", "bad.csv:2: qw,qx,qy,qz: not a unit quaternion");
  refused(header + "a.png,1,2,3,1,0,0,0\na.png,1,2,3,1,0,0,0\n",
          "bad.csv:3: image: 'a.png' listed twice");
  refused(header + ",1,2,3,1,0,0,0\n", "bad.csv:2: image: empty");
  refused("", "bad.csv: empty");
}

TEST(CameraToBase, RoundTripsExactly) {
  const vvs::test::TempDir dir;
  const HandEyeScene s =
      hand_eye_scene(parse_board("chessboard:9x6:25"), test::truth_rig().left, 1, 8);
  CameraToBase c;
  c.base_T_camL = s.base_T_camL;
  c.hand_T_board = s.hand_T_board;
  c.board = "chessboard:9x6:25";
  c.views = 12;
  c.reprojection_rms_px = 0.081;
  c.translation_rms_mm = 0.12;
  c.rotation_rms_deg = 0.013;
  c.calibrated_at = "2026-12-12T13:58:00Z";
  const auto file = dir.path() / "camera_to_base.yaml";
  save_camera_to_base(file, c);
  EXPECT_TRUE(load_camera_to_base(file).isApprox(s.base_T_camL, 1e-14));
  const CameraToBase back = load_camera_to_base_file(file);
  ASSERT_TRUE(back.hand_T_board);
  EXPECT_TRUE(back.hand_T_board->isApprox(s.hand_T_board, 1e-14));
  EXPECT_EQ(back.board, c.board);
  EXPECT_EQ(back.views, 12);
  EXPECT_DOUBLE_EQ(back.reprojection_rms_px, 0.081);
  EXPECT_EQ(back.calibrated_at, c.calibrated_at);
}

TEST(CameraToBase, BrokenFilesAreRefusedNamingFileAndKey) {
  const vvs::test::TempDir dir;
  const std::string pose =
      "base_T_camL:\n  translation_m: [1, 0, 0.5]\n  rotation_wxyz: [1, 0, 0, 0]\n";
  const auto refused = [&](const std::string& text, const std::string& part) {
    const auto f = dir.write("c2b.yaml", text);
    try {
      load_camera_to_base(f);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const ConfigError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("c2b.yaml"), std::string::npos) << m;
      EXPECT_NE(m.find(part), std::string::npos) << m;
    }
  };
  EXPECT_NO_THROW(load_camera_to_base(dir.write("ok.yaml", "version: 1\n" + pose)));
  refused("version: 1\n", "base_T_camL");
  refused(pose, "version");
  refused("version: 2\n" + pose, "version");
  refused("version: 1\n" + pose + "bord: x\n", "bord");
  refused(
      "version: 1\nbase_T_camL:\n  translation_m: [1, 0, 0.5]\n  rotation_wxyz: [1, 0, 0, 0.2]\n",
      "base_T_camL.rotation_wxyz");
  refused(
      "version: 1\nbase_T_camL:\n  translation_m: [1000, 0, 0.5]\n  rotation_wxyz: [1, 0, 0, 0]\n",
      "base_T_camL.translation_m");
  refused("version: 1\nbase_T_camL:\n  translation_m: [1, 0]\n  rotation_wxyz: [1, 0, 0, 0]\n",
          "base_T_camL.translation_m");
  refused(
      "version: 1\nbase_T_camL:\n  translation_m: [1, 0, 0]\n  rotation_wxyz: [1, 0, 0, 0]\n"
      "  scale: 1\n",
      "base_T_camL.scale");
  refused("version: 1\n" + pose + "views: 1\n", "views");
}

}  // namespace
}  // namespace vvs::calib
