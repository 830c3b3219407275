#pragma once
// A calibration board: what it looks like, where its corners are in its own
// frame, how to find them in an image and how to print it. Set-up only.
//
// Spec strings (lengths in millimetres, as printed on the board):
//   chessboard:COLSxROWS:SQUARE            e.g. chessboard:9x6:25
//       COLS x ROWS inner corners; one count odd and the other even, so that a
//       half turn of the board cannot be mistaken for the board itself.
//   charuco:COLSxROWS:SQUARE:MARKER:DICT   e.g. charuco:8x6:30:22:DICT_4X4_50
//       COLS x ROWS squares, ArUco markers of MARKER mm from OpenCV's DICT.
//
// Board frame (metres): x along a row to the right, y down the columns, z into
// the board (the printed side faces -z), so a board seen head-on and upright
// has camera_T_board = identity rotation.
//   chessboard: origin at the first inner corner; corner id = row * COLS + col
//       at (col, row) * square. The square diagonally outside corner 0 is white
//       (draw_board prints it so): findChessboardCornersSB then numbers the
//       corners from there whatever the board's in-plane rotation.
//   ChArUco: OpenCV's frame: origin at the board's outer top-left corner, inner
//       corner id = row * (COLS - 1) + col at (col + 1, row + 1) * square.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

namespace vvs::calib {

struct Board {
  enum class Kind { chessboard, charuco };
  Kind kind = Kind::chessboard;
  int cols = 0, rows = 0;  // chessboard: inner corners; ChArUco: squares
  double square_m = 0;     // side of one square
  double marker_m = 0;     // ChArUco only
  std::string dictionary;  // ChArUco only: an OpenCV DICT_* name
  std::string spec;        // the string it was parsed from (for reports and files)

  // Corners a full view shows: chessboard COLS*ROWS, ChArUco (COLS-1)*(ROWS-1).
  int corner_count() const;
  // Board-frame position of corner `id` (0 <= id < corner_count()), z = 0.
  cv::Point3f corner(int id) const;
  std::vector<cv::Point3f> corners(const std::vector<int>& ids) const;
  // The printed area (squares, without the white margin) in the board frame:
  // x in [min.x, max.x], y in [min.y, max.y].
  cv::Point2d area_min() const;
  cv::Point2d area_max() const;
};

// Throws CalibError naming the spec, the field and what is allowed.
Board parse_board(std::string_view spec);

// Corners found in one image, in the order of `ids`, pixel-centre convention
// (OpenCV's: the centre of the top-left pixel is (0, 0)).
struct BoardDetection {
  std::vector<int> ids;
  std::vector<cv::Point2f> image_points;
  std::size_t size() const { return ids.size(); }
};

// Finds the board in an 8-bit grey image. A chessboard must show every corner
// (findChessboardCornersSB, sub-pixel accurate); a ChArUco board may be partly
// hidden: its corners are interpolated from the markers found, and a view
// counts when it has at least `min_charuco_corners` corners not all on one
// line. Returns nullopt with the reason in `why` when the board is not found.
std::optional<BoardDetection> detect_board(const Board& board, const cv::Mat& grey,
                                           std::string* why = nullptr, int min_charuco_corners = 8);

// The board as a printable 8-bit image: `pixels_per_square` per square and a
// white margin of `margin_squares` squares (findChessboardCornersSB needs about
// one square of white around the board). The image's top-left pixel edge is
// at board-frame `origin` (metres); one pixel is 1 / pixels_per_metre.
struct BoardImage {
  cv::Mat image;
  cv::Point2d origin;
  double pixels_per_metre = 0;
};
BoardImage draw_board(const Board& board, int pixels_per_square, double margin_squares = 1.0);

}  // namespace vvs::calib
