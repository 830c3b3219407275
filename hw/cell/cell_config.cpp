#include "hw/cell/cell_config.hpp"

#include <numbers>

#include "common/pose_config.hpp"
#include "host/synth/motion.hpp"

namespace vvs::cell {

namespace {
constexpr double kDeg = std::numbers::pi / 180;
}

CellConfig load_cell_config(const std::filesystem::path& file) {
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  CellConfig c;
  c.robot = root.path("robot");
  c.stereo = root.path("stereo");
  c.base_T_left = read_pose_mm_deg(root.section("camera_to_base"), 10'000.0);
  c.hand_T_m = read_pose_mm_deg(root.section("grasp"), 2000.0);
  c.object_m = root.path("object_m");
  auto f = root.section("object_f");
  c.object_f = f.path("description");
  c.base_T_f = read_pose_mm_deg(f, 10'000.0);
  c.motion = f.text("motion", "static");
  try {
    synth::motion_duration(c.motion);
  } catch (const std::invalid_argument& e) {
    f.fail("motion", e.what());
  }
  c.motion_start_s = f.number("motion_start_s", 0.0, 3600.0, 0.0);
  const auto q = root.numbers<7>("start_joints_deg", -180.0, 180.0);
  for (std::size_t i = 0; i < 7; ++i) c.start_joints_rad[i] = q[i] * kDeg;
  auto cams = root.section("cameras");
  c.fps = cams.number("fps", 1.0, 200.0, 25.0);
  c.noise = cams.numbers<2>("noise", 0.0, 50.0);
  c.supersample = static_cast<int>(cams.integer("supersample", 1, 8, 3));
  c.seed = static_cast<std::uint64_t>(cams.integer("seed", 0, 1'000'000'000, 1));
  c.shared_memory = cams.text("shared_memory", "/vvs-frames-cell");
  doc.finish();
  return c;
}

}  // namespace vvs::cell
