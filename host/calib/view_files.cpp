#include "host/calib/view_files.hpp"

#include <algorithm>
#include <cctype>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "host/calib/calib_error.hpp"

namespace vvs::calib {
namespace {

bool is_image(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static const std::set<std::string> kExtensions = {".png", ".jpg",  ".jpeg", ".bmp",
                                                    ".tif", ".tiff", ".pgm",  ".ppm"};
  return kExtensions.count(ext) > 0;
}

std::set<std::string> images_in(const std::filesystem::path& dir) {
  if (!std::filesystem::is_directory(dir))
    throw CalibError(dir.string() + ": no such folder (expected DIR/left and DIR/right)");
  std::set<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_regular_file() && is_image(e.path())) names.insert(e.path().filename().string());
  return names;
}

std::string size_text(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

}  // namespace

std::vector<ImagePair> list_stereo_pairs(const std::filesystem::path& dir,
                                         std::vector<std::string>& warnings) {
  const auto left = images_in(dir / "left"), right = images_in(dir / "right");
  std::vector<ImagePair> pairs;
  for (const auto& n : left) {
    if (right.count(n) == 0) {
      warnings.push_back((dir / "left" / n).string() + ": no right/" + n + "; skipped");
      continue;
    }
    pairs.push_back({n, dir / "left" / n, dir / "right" / n});
  }
  for (const auto& n : right)
    if (left.count(n) == 0)
      warnings.push_back((dir / "right" / n).string() + ": no left/" + n + "; skipped");
  return pairs;
}

cv::Mat load_grey(const std::filesystem::path& file) {
  if (!std::filesystem::exists(file)) throw CalibError(file.string() + ": no such image");
  cv::Mat img = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw CalibError(file.string() + ": not an image OpenCV can read");
  return img;
}

std::vector<StereoView> detect_stereo_views(const Board& board, const std::vector<ImagePair>& pairs,
                                            cv::Size& image_size,
                                            std::vector<std::string>& warnings) {
  std::vector<StereoView> views;
  image_size = cv::Size();
  std::filesystem::path first;
  for (const auto& p : pairs) {
    StereoView v;
    v.name = p.name;
    for (const auto* file : {&p.left, &p.right}) {
      const cv::Mat img = load_grey(*file);
      if (image_size.empty()) {
        image_size = img.size();
        first = *file;
      } else if (img.size() != image_size) {
        throw CalibError(file->string() + ": " + size_text(img.size()) + " pixels, but " +
                         first.string() + " has " + size_text(image_size) +
                         " (all images must have one size)");
      }
      std::string why;
      auto d = detect_board(board, img, &why);
      if (!d) warnings.push_back(file->string() + ": board not found (" + why + "); skipped");
      (file == &p.left ? v.left : v.right) = std::move(d);
    }
    views.push_back(std::move(v));
  }
  return views;
}

std::vector<HandEyeView> detect_hand_eye_views(const Board& board,
                                               const std::vector<RobotPose>& poses,
                                               const std::filesystem::path& images_dir,
                                               cv::Size image_size,
                                               std::vector<std::string>& warnings) {
  std::vector<HandEyeView> views;
  for (const auto& p : poses) {
    const auto file = images_dir / p.image;
    const cv::Mat img = load_grey(file);
    if (img.size() != image_size)
      throw CalibError(file.string() + ": " + size_text(img.size()) +
                       " pixels, but the stereo calibration is for " + size_text(image_size));
    std::string why;
    auto d = detect_board(board, img, &why);
    if (!d) {
      warnings.push_back(file.string() + ": board not found (" + why + "); pose skipped");
      continue;
    }
    views.push_back({p.image, p.base_T_hand, std::move(*d)});
  }
  return views;
}

}  // namespace vvs::calib
