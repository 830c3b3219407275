#pragma once
// The taught relative pose (p_r, o_r) of the PBVS law: ObjectM's pose in
// ObjectF's frame, as `vision-server teach` stores it, with the names of the
// parts and the images it was taught from. Written atomically (a crash never
// leaves a half file: common/atomic_file.hpp), read strictly (every key
// checked, unknown keys refused, errors naming file and key). Set-up I/O only.
//
//   # vvs taught relative pose
//   version: 1
//   object_m: plug
//   object_f: jack
//   translation_m: [0.01, 0.01, 0.01]             # p_r, in ObjectF's frame
//   rotation_wxyz: [1, 0, 0, 0]                   # o_r, a unit quaternion
//   taught_at: "2026-12-12T13:58:00Z"
//   left_image: teach-left.png                    # optional
//   right_image: teach-right.png                  # optional

#include <filesystem>
#include <string>

#include <Eigen/Geometry>

namespace vvs::pbvs {

struct TaughtPose {
  std::string object_m, object_f;
  Eigen::Isometry3d f_T_m = Eigen::Isometry3d::Identity();
  std::string taught_at;                // UTC, ISO 8601
  std::string left_image, right_image;  // may be empty
};

// Throws vvs::ConfigError naming the file and key.
TaughtPose load_taught_pose(const std::filesystem::path& file);
// Throws std::system_error (the old file is then untouched), or
// std::invalid_argument for a pose that is not finite or a name or time left empty.
void save_taught_pose(const std::filesystem::path& file, const TaughtPose& pose);

}  // namespace vvs::pbvs
