#include "hw/sim/cell/cell_config.hpp"

#include <numbers>

#include "common/pose_config.hpp"
#include "common/units.hpp"
#include "controller/kinematics/srs_ik.hpp"
#include "host/synth/motion.hpp"

namespace vvs::cell {

namespace {}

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
  for (std::size_t i = 0; i < 7; ++i) c.start_joints_rad[i] = q[i] * vvs::kRadPerDeg;
  if (root.has("start_m_in_f"))
    c.start_m_in_f = read_pose_mm_deg(root.section("start_m_in_f"), 2000.0);
  auto cams = root.section("cameras");
  c.fps = cams.number("fps", 1.0, 200.0, 25.0);
  c.noise = cams.numbers<2>("noise", 0.0, 50.0);
  c.supersample = static_cast<int>(cams.integer("supersample", 1, 8, 3));
  c.seed = static_cast<std::uint64_t>(cams.integer("seed", 0, 1'000'000'000, 1));
  c.shared_memory = cams.text("shared_memory", "/vvs-frames-cell");
  if (auto look = cams.optional_section("look")) {
    if (look->has("light_direction")) {
      const auto d = look->numbers<3>("light_direction", -1e3, 1e3);
      const Eigen::Vector3d base(d[0], d[1], d[2]);
      if (base.norm() < 1e-9)
        look->fail("light_direction", "must not be zero (leave it out for a light at the camera)");
      c.shading.light_direction = c.base_T_left.linear().transpose() * base.normalized();
    }
    c.shading.ambient = look->number("ambient", 0.0, 1.0, c.shading.ambient);
    c.shading.diffuse = look->number("diffuse", 0.0, 2.0, c.shading.diffuse);
    c.shading.specular = look->number("specular", 0.0, 1.0, c.shading.specular);
    c.shading.shininess = look->number("shininess", 1.0, 1000.0, c.shading.shininess);
    c.untextured = look->boolean("untextured", false);
  }
  doc.finish();
  return c;
}

std::array<double, 7> start_joints(const CellConfig& cell, const kin::RobotModel& robot) {
  kin::Joints hint;
  for (int i = 0; i < 7; ++i) hint[i] = cell.start_joints_rad[static_cast<std::size_t>(i)];
  if (!cell.start_m_in_f) {
    if (!robot.within_limits(hint))
      throw std::runtime_error("start_joints_deg: outside the joint limits");
    return cell.start_joints_rad;
  }
  const Eigen::Isometry3d base_T_tool =
      cell.base_T_f * *cell.start_m_in_f * cell.hand_T_m.inverse();
  auto ik = kin::solve_ik(robot, base_T_tool, kin::arm_angle(robot, hint),
                          kin::branch_of(robot, hint), &hint);
  if (!kin::has_solution(ik.status))
    ik = kin::solve_ik_any(robot, base_T_tool, kin::arm_angle(robot, hint));
  if (!kin::has_solution(ik.status))
    throw std::runtime_error("start_m_in_f: the arm cannot put ObjectM there (" +
                             std::string(kin::to_string(ik.status)) + ")");
  std::array<double, 7> q{};
  for (std::size_t i = 0; i < 7; ++i) q[i] = ik.q[static_cast<int>(i)];
  return q;
}

}  // namespace vvs::cell
