#pragma once
// Board views from image files, for the command line tool: stereo pairs from a
// folder and the images of a hand-eye run, with the board detected in each.
// A view without the board is skipped with a warning naming the file (the
// calibration then says whether enough remain); an unreadable image, or one of
// another size than the rest, is an error naming the file. Set-up only.

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "host/calib/board.hpp"
#include "host/calib/hand_eye.hpp"
#include "host/calib/robot_poses.hpp"
#include "host/calib/stereo_calibrate.hpp"

namespace vvs::calib {

struct ImagePair {
  std::string name;  // the file name both sides share
  std::filesystem::path left, right;
};

// DIR/left/NAME and DIR/right/NAME for every image NAME (.png .jpg .jpeg .bmp
// .tif .tiff .pgm .ppm) in both, sorted by name; a NAME on one side only is a
// warning. Throws CalibError when DIR/left or DIR/right is missing.
std::vector<ImagePair> list_stereo_pairs(const std::filesystem::path& dir,
                                         std::vector<std::string>& warnings);

// An image file as 8-bit grey (colour converted); throws CalibError naming it.
cv::Mat load_grey(const std::filesystem::path& file);

// Detects the board in both images of every pair. `image_size` gets the size
// all images share (throws CalibError naming the first that differs).
std::vector<StereoView> detect_stereo_views(const Board& board, const std::vector<ImagePair>& pairs,
                                            cv::Size& image_size,
                                            std::vector<std::string>& warnings);

// The image of each robot pose (images_dir / pose.image) with the board found
// in it; the images must have `image_size` (the stereo calibration's).
std::vector<HandEyeView> detect_hand_eye_views(const Board& board,
                                               const std::vector<RobotPose>& poses,
                                               const std::filesystem::path& images_dir,
                                               cv::Size image_size,
                                               std::vector<std::string>& warnings);

}  // namespace vvs::calib
