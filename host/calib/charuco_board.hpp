#pragma once
// Internal to host/calib: the OpenCV ChArUco board behind a Board (kept out of
// board.hpp so that users of Board do not include the aruco module).

#include <string>

#include <opencv2/aruco/charuco.hpp>

#include "host/calib/board.hpp"

namespace vvs::calib {

// Index into cv::aruco::PREDEFINED_DICTIONARY_NAME, or -1 for an unknown name.
int dictionary_id(const std::string& name);
// `b` must be a parsed ChArUco board.
cv::Ptr<cv::aruco::CharucoBoard> make_charuco_board(const Board& b);

}  // namespace vvs::calib
