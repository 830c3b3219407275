#include "host/calib/board.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "host/calib/calib_error.hpp"
#include "host/calib/charuco_board.hpp"

namespace vvs::calib {
namespace {

// OpenCV's predefined dictionaries, in the order of cv::aruco::PREDEFINED_DICTIONARY_NAME.
constexpr std::array<std::string_view, 21> kDictionaries = {
    "DICT_4X4_50",         "DICT_4X4_100",       "DICT_4X4_250",       "DICT_4X4_1000",
    "DICT_5X5_50",         "DICT_5X5_100",       "DICT_5X5_250",       "DICT_5X5_1000",
    "DICT_6X6_50",         "DICT_6X6_100",       "DICT_6X6_250",       "DICT_6X6_1000",
    "DICT_7X7_50",         "DICT_7X7_100",       "DICT_7X7_250",       "DICT_7X7_1000",
    "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9", "DICT_APRILTAG_36h10",
    "DICT_APRILTAG_36h11"};

std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t at = s.find(sep, start);
    out.push_back(
        s.substr(start, at == std::string_view::npos ? std::string_view::npos : at - start));
    if (at == std::string_view::npos) return out;
    start = at + 1;
  }
}

[[noreturn]] void refuse(std::string_view spec, const std::string& what) {
  throw CalibError("board '" + std::string(spec) + "': " + what +
                   " (expected chessboard:COLSxROWS:SQUARE_MM or "
                   "charuco:COLSxROWS:SQUARE_MM:MARKER_MM:DICT_NAME)");
}

int parse_count(std::string_view spec, std::string_view text, const char* what) {
  int v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size())
    refuse(spec, std::string(what) + " '" + std::string(text) + "' is not a whole number");
  if (v < 3 || v > 64) refuse(spec, std::string(what) + " must be 3..64, got " + std::to_string(v));
  return v;
}

double parse_mm(std::string_view spec, std::string_view text, const char* what) {
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v))
    refuse(spec, std::string(what) + " '" + std::string(text) + "' is not a number of mm");
  if (!(v >= 1 && v <= 1000))
    refuse(spec, std::string(what) + " must be 1..1000 mm, got " + std::string(text));
  return v * 1e-3;
}

// cornerSubPix on each corner with its own window half-size (pixels, from
// `half_window(i)`): a window must not reach another edge of the pattern, and
// how far that is depends on the perspective at each corner.
template <typename HalfWindow>
void refine_corners(const cv::Mat& grey, std::vector<cv::Point2f>& corners,
                    HalfWindow half_window) {
  const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-4);
  std::vector<cv::Point2f> one(1);
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const int w = std::clamp(static_cast<int>(half_window(i)), 2, 15);
    one[0] = corners[i];
    cv::cornerSubPix(grey, one, cv::Size(w, w), cv::Size(-1, -1), stop);
    corners[i] = one[0];
  }
}

}  // namespace

int dictionary_id(const std::string& name) {
  for (std::size_t i = 0; i < kDictionaries.size(); ++i)
    if (kDictionaries[i] == name) return static_cast<int>(i);
  return -1;
}

cv::Ptr<cv::aruco::CharucoBoard> make_charuco_board(const Board& b) {
  const auto dict = cv::aruco::getPredefinedDictionary(dictionary_id(b.dictionary));
  return cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(b.square_m),
                                         static_cast<float>(b.marker_m), dict);
}

int Board::corner_count() const {
  return kind == Kind::chessboard ? cols * rows : (cols - 1) * (rows - 1);
}

cv::Point3f Board::corner(int id) const {
  if (kind == Kind::chessboard)
    return {static_cast<float>((id % cols) * square_m), static_cast<float>((id / cols) * square_m),
            0.f};
  // OpenCV's ChArUco numbering (checked against CharucoBoard::chessboardCorners in the tests).
  const int c = id % (cols - 1), r = id / (cols - 1);
  return {static_cast<float>((c + 1) * square_m), static_cast<float>((r + 1) * square_m), 0.f};
}

std::vector<cv::Point3f> Board::corners(const std::vector<int>& ids) const {
  std::vector<cv::Point3f> out;
  out.reserve(ids.size());
  for (const int id : ids) out.push_back(corner(id));
  return out;
}

cv::Point2d Board::area_min() const {
  return kind == Kind::chessboard ? cv::Point2d(-square_m, -square_m) : cv::Point2d(0, 0);
}

cv::Point2d Board::area_max() const {
  // Chessboard squares run from -1 to COLS squares (inner corners 0..COLS-1);
  // ChArUco squares from 0 to COLS: the same far edge.
  return {cols * square_m, rows * square_m};
}

Board parse_board(std::string_view spec) {
  const auto fields = split(spec, ':');
  Board b;
  b.spec = std::string(spec);
  if (fields[0] == "chessboard") {
    if (fields.size() != 3) refuse(spec, "a chessboard has 3 fields");
    b.kind = Board::Kind::chessboard;
  } else if (fields[0] == "charuco") {
    if (fields.size() != 5) refuse(spec, "a ChArUco board has 5 fields");
    b.kind = Board::Kind::charuco;
  } else {
    refuse(spec, "unknown board type '" + std::string(fields[0]) + "'");
  }
  const auto size = split(fields[1], 'x');
  if (size.size() != 2) refuse(spec, "size '" + std::string(fields[1]) + "' is not COLSxROWS");
  b.cols = parse_count(spec, size[0], "COLS");
  b.rows = parse_count(spec, size[1], "ROWS");
  b.square_m = parse_mm(spec, fields[2], "SQUARE");
  if (b.kind == Board::Kind::chessboard) {
    // A board with both counts odd or both even looks the same after a half
    // turn, so the corner numbering (and hand_T_board) could flip between views.
    if ((b.cols + b.rows) % 2 == 0)
      refuse(spec, "inner corners " + std::to_string(b.cols) + "x" + std::to_string(b.rows) +
                       " must be one odd and one even count (e.g. 9x6), else a half turn of "
                       "the board is ambiguous");
    return b;
  }
  b.marker_m = parse_mm(spec, fields[3], "MARKER");
  if (!(b.marker_m < b.square_m * 0.95))
    refuse(spec, "MARKER must be smaller than SQUARE (leave a white rim)");
  b.dictionary = std::string(fields[4]);
  const int id = dictionary_id(b.dictionary);
  if (id < 0) {
    std::string names;
    for (const auto n : kDictionaries) names += (names.empty() ? "" : ", ") + std::string(n);
    refuse(spec, "unknown dictionary '" + b.dictionary + "'; one of " + names);
  }
  const int markers = b.cols * b.rows / 2;
  const int available = cv::aruco::getPredefinedDictionary(id)->bytesList.rows;
  if (markers > available)
    refuse(spec, std::to_string(b.cols) + "x" + std::to_string(b.rows) + " squares need " +
                     std::to_string(markers) + " markers but " + b.dictionary + " has " +
                     std::to_string(available));
  return b;
}

std::optional<BoardDetection> detect_board(const Board& board, const cv::Mat& grey,
                                           std::string* why, int min_charuco_corners) {
  auto fail = [&](const std::string& w) -> std::optional<BoardDetection> {
    if (why != nullptr) *why = w;
    return std::nullopt;
  };
  if (grey.empty() || grey.type() != CV_8UC1) return fail("not an 8-bit grey image");
  BoardDetection d;
  if (board.kind == Board::Kind::chessboard) {
    std::vector<cv::Point2f> corners;
    // The quick search first; EXHAUSTIVE (several times slower) only when it fails
    // (small or steeply tilted boards). The corners are refined below either way.
    const cv::Size pattern(board.cols, board.rows);
    if (!cv::findChessboardCornersSB(grey, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE) &&
        !cv::findChessboardCornersSB(grey, pattern, corners,
                                     cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE))
      return fail("no " + std::to_string(board.cols) + "x" + std::to_string(board.rows) +
                  " chessboard (every inner corner must be visible)");
    refine_corners(grey, corners, [&](std::size_t i) {
      double nearest = 1e9;  // the neighbouring corners are about a square away
      for (std::size_t j = 0; j < corners.size(); ++j)
        if (j != i) nearest = std::min(nearest, cv::norm(corners[i] - corners[j]));
      return 0.3 * nearest;
    });
    d.image_points = std::move(corners);
    d.ids.resize(d.image_points.size());
    for (std::size_t i = 0; i < d.ids.size(); ++i) d.ids[i] = static_cast<int>(i);
    return d;
  }
  const auto cb = make_charuco_board(board);
  std::vector<std::vector<cv::Point2f>> marker_corners, rejected;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(grey, cb->dictionary, marker_corners, marker_ids,
                           cv::aruco::DetectorParameters::create(), rejected);
  if (marker_ids.empty()) return fail("no ArUco marker of " + board.dictionary);
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, cb, corners, ids);
  if (static_cast<int>(ids.size()) < min_charuco_corners)
    return fail(std::to_string(ids.size()) + " ChArUco corners, need at least " +
                std::to_string(min_charuco_corners));
  if (cv::aruco::testCharucoCornersCollinear(cb, ids))
    return fail("the ChArUco corners found all lie on one line");
  // OpenCV 4.6's interpolated ChArUco corners lie about half a pixel off (down
  // and right) in our synthetic images, where cornerSubPix finds them within a
  // tenth of a pixel (tests/host/calib/test_board.cpp), so they are refined again,
  // in a window that stays clear of the nearest marker's corner.
  refine_corners(grey, corners, [&](std::size_t i) {
    double nearest = 1e9;
    for (const auto& m : marker_corners)
      for (const auto& q : m) nearest = std::min(nearest, cv::norm(corners[i] - q));
    return 0.6 * nearest;  // the window's corner (√2·w) stays short of it
  });
  d.ids = std::move(ids);
  d.image_points = std::move(corners);
  return d;
}

BoardImage draw_board(const Board& board, int pixels_per_square, double margin_squares) {
  if (pixels_per_square < 8) throw CalibError("draw_board: need at least 8 pixels per square");
  BoardImage out;
  out.pixels_per_metre = pixels_per_square / board.square_m;
  const int margin = static_cast<int>(std::lround(margin_squares * pixels_per_square));
  const cv::Point2d a = board.area_min();
  out.origin = a - cv::Point2d(margin, margin) / out.pixels_per_metre;
  const int squares_x = board.kind == Board::Kind::chessboard ? board.cols + 1 : board.cols;
  const int squares_y = board.kind == Board::Kind::chessboard ? board.rows + 1 : board.rows;
  const cv::Size size(squares_x * pixels_per_square + 2 * margin,
                      squares_y * pixels_per_square + 2 * margin);
  if (board.kind == Board::Kind::charuco) {
    make_charuco_board(board)->draw(size, out.image, margin, 1);
    return out;
  }
  out.image = cv::Mat(size, CV_8UC1, cv::Scalar(255));
  for (int r = 0; r < squares_y; ++r)
    for (int c = 0; c < squares_x; ++c)
      if ((r + c) % 2 == 1)  // the square outside corner 0 (c = r = 0) stays white
        out.image(cv::Rect(margin + c * pixels_per_square, margin + r * pixels_per_square,
                           pixels_per_square, pixels_per_square))
            .setTo(0);
  return out;
}

}  // namespace vvs::calib
