#include "host/calib/camera_to_base.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "common/atomic_file.hpp"
#include "common/config_reader.hpp"

namespace vvs::calib {
namespace {

Eigen::Isometry3d read_transform(ConfigSection s) {
  // A camera or a board further than 20 m from the robot is a unit mistake.
  const auto p = s.numbers<3>("translation_m", -20.0, 20.0);
  const auto q = s.numbers<4>("rotation_wxyz", -1.0, 1.0);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(norm - 1.0) < 1e-6))
    s.fail("rotation_wxyz",
           "not a unit quaternion (norm " + std::to_string(norm) + "); scalar first: w, x, y, z");
  Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
  x.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  x.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return x;
}

std::string transform_yaml(const char* key, const Eigen::Isometry3d& x, const char* comment) {
  const Eigen::Quaterniond q(x.linear());
  const Eigen::Vector3d p = x.translation();
  char s[400];
  std::snprintf(s, sizeof s,
                "%s:  # %s\n  translation_m: [%.15g, %.15g, %.15g]\n"
                "  rotation_wxyz: [%.15g, %.15g, %.15g, %.15g]\n",
                key, comment, p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
  return s;
}

void check_text(const std::string& s) {
  for (const char c : s)
    if (c == '"' || c == '\\' || static_cast<unsigned char>(c) < 0x20)
      throw std::invalid_argument(
          "save_camera_to_base: quote, backslash or control character in '" + s + "'");
}

}  // namespace

CameraToBase load_camera_to_base_file(const std::filesystem::path& file) {
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  if (root.integer("version", 1, 1) != 1) root.fail("version", "must be 1");
  CameraToBase c;
  c.base_T_camL = read_transform(root.section("base_T_camL"));
  if (auto s = root.optional_section("hand_T_board")) c.hand_T_board = read_transform(*s);
  c.board = root.text("board", "");
  c.views = static_cast<int>(root.integer("views", 3, 100000, 0));
  c.reprojection_rms_px = root.number("reprojection_rms_px", 0.0, 1000.0, 0.0);
  c.translation_rms_mm = root.number("translation_rms_mm", 0.0, 1e5, 0.0);
  c.rotation_rms_deg = root.number("rotation_rms_deg", 0.0, 180.0, 0.0);
  c.calibrated_at = root.text("calibrated_at", "");
  doc.finish();
  return c;
}

Eigen::Isometry3d load_camera_to_base(const std::filesystem::path& file) {
  return load_camera_to_base_file(file).base_T_camL;
}

void save_camera_to_base(const std::filesystem::path& file, const CameraToBase& c) {
  if (!c.base_T_camL.matrix().allFinite() ||
      (c.hand_T_board && !c.hand_T_board->matrix().allFinite()))
    throw std::invalid_argument("save_camera_to_base: a transform is not finite");
  check_text(c.board);
  check_text(c.calibrated_at);
  std::string y = "# vvs camera-to-base calibration (eye-to-hand; host/calib/camera_to_base.hpp)\n";
  y += "version: 1\n";
  y += transform_yaml("base_T_camL", c.base_T_camL, "maps left-camera coordinates to base ones");
  if (c.hand_T_board)
    y += transform_yaml("hand_T_board", *c.hand_T_board, "maps board coordinates to hand ones");
  if (!c.board.empty()) y += "board: \"" + c.board + "\"\n";
  char s[256];
  if (c.views > 0) {
    std::snprintf(s, sizeof s,
                  "views: %d\nreprojection_rms_px: %.6g\ntranslation_rms_mm: %.6g\n"
                  "rotation_rms_deg: %.6g\n",
                  c.views, c.reprojection_rms_px, c.translation_rms_mm, c.rotation_rms_deg);
    y += s;
  }
  if (!c.calibrated_at.empty()) y += "calibrated_at: \"" + c.calibrated_at + "\"\n";
  write_file_atomically(file, y);
}

}  // namespace vvs::calib
