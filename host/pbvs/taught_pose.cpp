#include "host/pbvs/taught_pose.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "common/atomic_file.hpp"
#include "common/config_reader.hpp"

namespace vvs::pbvs {

TaughtPose load_taught_pose(const std::filesystem::path& file) {
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  TaughtPose t;
  if (root.integer("version", 1, 1) != 1) root.fail("version", "must be 1");
  t.object_m = root.text("object_m");
  t.object_f = root.text("object_f");
  if (t.object_m.empty()) root.fail("object_m", "must name a part");
  if (t.object_f.empty()) root.fail("object_f", "must name a part");
  const auto p = root.numbers<3>("translation_m", -10.0, 10.0);
  const auto q = root.numbers<4>("rotation_wxyz", -1.0, 1.0);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(norm - 1.0) < 1e-6))
    root.fail("rotation_wxyz", "not a unit quaternion (norm " + std::to_string(norm) + ")");
  t.f_T_m.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  t.f_T_m.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  t.taught_at = root.text("taught_at");
  t.left_image = root.text("left_image", "");
  t.right_image = root.text("right_image", "");
  doc.finish();
  return t;
}

void save_taught_pose(const std::filesystem::path& file, const TaughtPose& t) {
  if (!t.f_T_m.matrix().allFinite())
    throw std::invalid_argument("save_taught_pose: the pose is not finite");
  // What load_taught_pose requires, so that no saved file is one it refuses.
  if (t.object_m.empty() || t.object_f.empty() || t.taught_at.empty())
    throw std::invalid_argument("save_taught_pose: object_m, object_f and taught_at must be set");
  for (const std::string* s :
       {&t.object_m, &t.object_f, &t.taught_at, &t.left_image, &t.right_image})
    for (const char c : *s)
      if (c == '"' || c == '\\' || static_cast<unsigned char>(c) < 0x20)
        throw std::invalid_argument("save_taught_pose: quote, backslash or control character in '" +
                                    *s + "'");
  const Eigen::Quaterniond q(t.f_T_m.linear());
  const Eigen::Vector3d p = t.f_T_m.translation();
  char numbers[256];
  std::snprintf(
      numbers, sizeof numbers,
      "translation_m: [%.12g, %.12g, %.12g]\nrotation_wxyz: [%.15g, %.15g, %.15g, %.15g]\n", p.x(),
      p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
  std::string y = "# vvs taught relative pose: ObjectM in ObjectF's frame\nversion: 1\n";
  y += "object_m: \"" + t.object_m + "\"\nobject_f: \"" + t.object_f + "\"\n";
  y += numbers;
  y += "taught_at: \"" + t.taught_at + "\"\n";
  if (!t.left_image.empty()) y += "left_image: \"" + t.left_image + "\"\n";
  if (!t.right_image.empty()) y += "right_image: \"" + t.right_image + "\"\n";
  write_file_atomically(file, y);
}

}  // namespace vvs::pbvs
