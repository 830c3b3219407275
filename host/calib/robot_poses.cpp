#include "host/calib/robot_poses.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "common/atomic_file.hpp"
#include "host/calib/calib_error.hpp"

namespace vvs::calib {
namespace {

constexpr const char* kHeader = "image,x_mm,y_mm,z_mm,qw,qx,qy,qz";
constexpr const char* kColumns[] = {"image", "x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz"};

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

[[noreturn]] void fail_at(const std::filesystem::path& file, int line, const std::string& what) {
  throw CalibError(file.string() + ":" + std::to_string(line) + ": " + what);
}

}  // namespace

std::vector<RobotPose> load_robot_poses(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw CalibError(file.string() + ": cannot be read (no such file?)");
  const auto fail = [&](int line, const std::string& what) { fail_at(file, line, what); };
  std::vector<RobotPose> poses;
  std::set<std::string> names;
  bool header = false;
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    text = trim(text);
    if (text.empty() || text[0] == '#') continue;
    if (!header) {
      if (text != kHeader)
        fail(line, std::string("expected the header '") + kHeader + "', got '" + text + "'");
      header = true;
      continue;
    }
    std::vector<std::string> fields;
    std::stringstream row(text);
    for (std::string f; std::getline(row, f, ',');) fields.push_back(trim(f));
    if (!text.empty() && text.back() == ',') fields.emplace_back();
    if (fields.size() != 8)
      fail(line, "expected 8 comma-separated fields (" + std::string(kHeader) + "), got " +
                     std::to_string(fields.size()));
    if (fields[0].empty()) fail(line, "image: empty");
    if (!names.insert(fields[0]).second) fail(line, "image: '" + fields[0] + "' listed twice");
    double v[7];
    for (int k = 0; k < 7; ++k) {
      const std::string& f = fields[static_cast<std::size_t>(k + 1)];
      const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), v[k]);
      if (ec != std::errc() || end != f.data() + f.size() || !std::isfinite(v[k]))
        fail(line, std::string(kColumns[k + 1]) + ": '" + f + "' is not a finite number");
    }
    for (int k = 0; k < 3; ++k)
      if (std::abs(v[k]) > 1e5)
        fail(line, std::string(kColumns[k + 1]) + ": " + fields[static_cast<std::size_t>(k + 1)] +
                       " mm is beyond 100 m (millimetres expected)");
    const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
    if (!(std::abs(q.norm() - 1) < 1e-3))
      fail(line, "qw,qx,qy,qz: not a unit quaternion (norm " + std::to_string(q.norm()) +
                     "); scalar first: w, x, y, z");
    RobotPose p;
    p.image = fields[0];
    p.line = line;
    p.base_T_hand.linear() = q.normalized().toRotationMatrix();
    p.base_T_hand.translation() = Eigen::Vector3d(v[0], v[1], v[2]) * 1e-3;
    poses.push_back(std::move(p));
  }
  if (!header) throw CalibError(file.string() + ": empty (expected the header '" + kHeader + "')");
  return poses;
}

void save_robot_poses(const std::filesystem::path& file, const std::vector<RobotPose>& poses) {
  std::string out = "# base_T_hand per image: position in mm, orientation w, x, y, z\n";
  out += kHeader;
  out += '\n';
  for (const auto& p : poses) {
    if (p.image.find_first_of(",\n#") != std::string::npos)
      throw CalibError("save_robot_poses: image name '" + p.image + "' has ',', '#' or a newline");
    const Eigen::Vector3d t = p.base_T_hand.translation() * 1e3;
    const Eigen::Quaterniond q(p.base_T_hand.linear());
    char row[320];
    std::snprintf(row, sizeof row, ",%.9f,%.9f,%.9f,%.15f,%.15f,%.15f,%.15f\n", t.x(), t.y(), t.z(),
                  q.w(), q.x(), q.y(), q.z());
    out += p.image + row;
  }
  write_file_atomically(file, out);
}

}  // namespace vvs::calib
