// Boards: spec parsing, the corner numbering against OpenCV's, and the
// synthetic renderer checked against projected ground truth (the calibration
// tests trust these images, so their geometry is tested first).
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "host/calib/board.hpp"
#include "host/calib/board_renderer.hpp"
#include "host/calib/calib_error.hpp"
#include "host/calib/charuco_board.hpp"
#include "host/calib/synthetic_views.hpp"
#include "support/calib_fixtures.hpp"

namespace vvs::calib {
namespace {

void expect_refused(const std::string& spec, const std::string& part) {
  try {
    parse_board(spec);
    ADD_FAILURE() << spec << " was accepted";
  } catch (const CalibError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
        << spec << ": '" << e.what() << "' does not say '" << part << "'";
  }
}

TEST(Board, ParsesBothKinds) {
  const Board c = parse_board("chessboard:9x6:25");
  EXPECT_EQ(c.kind, Board::Kind::chessboard);
  EXPECT_EQ(c.cols, 9);
  EXPECT_EQ(c.rows, 6);
  EXPECT_DOUBLE_EQ(c.square_m, 0.025);
  EXPECT_EQ(c.corner_count(), 54);
  EXPECT_EQ(c.corner(10), cv::Point3f(0.025f, 0.025f, 0.f));
  const Board a = parse_board("charuco:8x6:30:22.5:DICT_5X5_100");
  EXPECT_EQ(a.kind, Board::Kind::charuco);
  EXPECT_EQ(a.cols, 8);
  EXPECT_EQ(a.rows, 6);
  EXPECT_DOUBLE_EQ(a.square_m, 0.030);
  EXPECT_DOUBLE_EQ(a.marker_m, 0.0225);
  EXPECT_EQ(a.dictionary, "DICT_5X5_100");
  EXPECT_EQ(a.corner_count(), 35);
}

TEST(Board, RefusesBadSpecsSayingWhy) {
  expect_refused("chess:9x6:25", "unknown board type 'chess'");
  expect_refused("chessboard:9x6", "a chessboard has 3 fields");
  expect_refused("chessboard:9by6:25", "is not COLSxROWS");
  expect_refused("chessboard:9x6:abc", "SQUARE 'abc' is not a number");
  expect_refused("chessboard:9x6:0.5", "SQUARE must be 1..1000 mm");
  expect_refused("chessboard:2x5:25", "COLS must be 3..64");
  expect_refused("chessboard:8x6:25", "one odd and one even");
  expect_refused("charuco:8x6:30:22", "a ChArUco board has 5 fields");
  expect_refused("charuco:8x6:30:30:DICT_4X4_50", "MARKER must be smaller than SQUARE");
  expect_refused("charuco:8x6:30:22:DICT_4X4_51", "unknown dictionary 'DICT_4X4_51'");
  expect_refused("charuco:12x10:30:22:DICT_4X4_50", "need 60 markers but DICT_4X4_50 has 50");
}

TEST(Board, CharucoCornersAreNumberedAsOpenCVDoes) {
  const Board b = parse_board("charuco:7x5:40:30:DICT_6X6_250");
  const auto cb = make_charuco_board(b);
  ASSERT_EQ(static_cast<int>(cb->chessboardCorners.size()), b.corner_count());
  for (int id = 0; id < b.corner_count(); ++id) {
    const cv::Point3f d = b.corner(id) - cb->chessboardCorners[static_cast<std::size_t>(id)];
    EXPECT_LT(cv::norm(d), 1e-7) << "corner " << id;
  }
}

// Rendered views of both boards: the corners found are where the true camera
// (with its distortion) projects the true corners.
TEST(BoardRender, CornersLandWhereTheCameraProjectsThem) {
  for (const char* spec : {"chessboard:9x6:25", "charuco:8x6:30:22:DICT_4X4_50"}) {
    const Board b = parse_board(spec);
    for (const bool left : {true, false}) {
      const auto& cam = left ? test::truth_rig().left : test::truth_rig().right;
      const auto poses = stereo_board_poses(b, test::truth_rig(), 3, 11);
      double worst = 0, sum = 0;
      int n = 0;
      for (std::size_t k = 0; k < poses.size(); ++k) {
        const Eigen::Isometry3d x = left ? poses[k] : test::truth_rig().right_T_left * poses[k];
        std::string why;
        const auto d = detect_board(b, test::renderer(spec, left).render(x, k), &why);
        ASSERT_TRUE(d) << spec << " view " << k << ": " << why;
        EXPECT_GE(static_cast<int>(d->size()), b.corner_count() * 3 / 4) << spec;
        const auto truth = project_corners(b, cam, x, d->ids);
        for (std::size_t i = 0; i < truth.size(); ++i) {
          const double e = cv::norm(truth[i] - d->image_points[i]);
          worst = std::max(worst, e);
          sum += e * e;
          ++n;
        }
      }
      const double rms = std::sqrt(sum / n);
      std::printf("%s, %s camera: corners found %.3f px RMS, %.3f px at worst from the truth\n",
                  spec, left ? "left" : "right", rms, worst);
      EXPECT_LT(rms, 0.1) << spec;
      EXPECT_LT(worst, 0.35) << spec;
    }
  }
}

// findChessboardCornersSB numbers the corners from the physical corner 0 also
// when the board is upside down (the board frame, and so hand_T_board, stays put).
TEST(BoardRender, ChessboardNumberingFollowsTheBoardThroughAHalfTurn) {
  const Board b = parse_board("chessboard:9x6:25");
  const auto& cam = test::truth_rig().left;
  for (const double turn : {0.0, std::numbers::pi / 2, std::numbers::pi}) {
    Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
    x.linear() = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).matrix();
    const Eigen::Vector3d centre(0.1, 0.0625, 0);
    x.translation() = Eigen::Vector3d(0.01, -0.01, 0.55) - x.linear() * centre;
    std::string why;
    const auto d = detect_board(b, test::renderer(b.spec, true).render(x, 3), &why);
    ASSERT_TRUE(d) << "turn " << turn << ": " << why;
    const auto truth = project_corners(b, cam, x, d->ids);
    for (std::size_t i = 0; i < truth.size(); ++i)
      ASSERT_LT(cv::norm(truth[i] - d->image_points[i]), 0.35)
          << "turn " << turn << " corner " << i;
  }
}

TEST(BoardRender, ABoardOutOfViewIsNotFound) {
  const Board b = parse_board("chessboard:9x6:25");
  Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
  x.translation() = Eigen::Vector3d(0.5, 0, 0.5);  // far to the right
  EXPECT_FALSE(board_in_view(b, test::truth_rig().left, x, 0));
  std::string why;
  EXPECT_FALSE(detect_board(b, test::renderer(b.spec, true).render(x, 1), &why));
  EXPECT_NE(why.find("no 9x6 chessboard"), std::string::npos) << why;
}

}  // namespace
}  // namespace vvs::calib
