// Stereo calibration on synthetic board images with known ground
// truth (calib_fixtures.hpp), the files they write read back, and the refusals.
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>

#include <gtest/gtest.h>

#include "calib/calib_fixtures.hpp"
#include "host/calib/calib_error.hpp"
#include "host/calib/stereo_calibrate.hpp"
#include "host/calib/synthetic_views.hpp"
#include "support/temp_dir.hpp"

namespace vvs::calib {
namespace {

constexpr double kDeg = 180 / std::numbers::pi;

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

double angle_deg(const Eigen::Matrix3d& r) {
  return Eigen::AngleAxisd(r).angle() * kDeg;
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

}  // namespace
}  // namespace vvs::calib
