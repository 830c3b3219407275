#include "hw/sim/cell/cell_cameras.hpp"

#include "common/clock.hpp"
#include "controller/kinematics/forward_kinematics.hpp"
#include "host/parts/part_model.hpp"
#include "host/synth/motion.hpp"

namespace vvs::cell {

namespace {
synth::SceneLook look_of(const CellConfig& c) {
  synth::SceneLook look;
  look.supersample = c.supersample;
  look.noise_left = c.noise[0];
  look.noise_right = c.noise[1];
  look.seed = c.seed;
  look.occluder = true;
  look.shading = c.shading;
  look.untextured = c.untextured;
  return look;
}
}  // namespace

CellCameras::CellCameras(const CellConfig& config, const kin::RobotModel& robot,
                         render::GlContext& gl)
    : config_(config),
      robot_(robot),
      scene_(gl, camera::load_stereo_calibration(config.stereo), look_of(config)),
      writer_(proto::ShmFrameWriter::create(config.shared_memory, scene_.rig().left.width,
                                            scene_.rig().left.height)),
      left_T_f0_(config.base_T_left.inverse() * config.base_T_f) {
  if (scene_.rig().left.width != scene_.rig().right.width ||
      scene_.rig().left.height != scene_.rig().right.height)
    throw std::runtime_error(config.stereo.string() + ": both cameras must have one image size");
  scene_.add_part(parts::load_part(config.object_m).mesh);
  scene_.add_part(parts::load_part(config.object_f).mesh);
  poses_.resize(2);
}

Eigen::Isometry3d CellCameras::object_f(double t_s, const CameraEffects& effects) const {
  const std::string& motion = effects.motion ? *effects.motion : config_.motion;
  const double start = effects.motion ? effects.motion_start_s : config_.motion_start_s;
  const double t = std::max(0.0, t_s - start);
  return synth::motion_pose(motion, std::min(t, synth::motion_duration(motion)), left_T_f0_);
}

const CellTruth& CellCameras::shoot(const std::array<double, 7>& joints_rad, double t_s,
                                    const CameraEffects& effects) {
  kin::Joints q;
  for (std::size_t i = 0; i < 7; ++i) q[static_cast<int>(i)] = joints_rad[i];
  truth_.joints_rad = joints_rad;
  truth_.scene_time_s = t_s;
  truth_.base_T_hand = kin::fk_tool(robot_, q);
  truth_.left_T_m = config_.base_T_left.inverse() * truth_.base_T_hand * config_.hand_T_m;
  truth_.left_T_f = object_f(t_s, effects);
  poses_[0] = truth_.left_T_m;
  poses_[1] = truth_.left_T_f;
  std::optional<Eigen::Isometry3d> occluder;
  if (effects.occluded) {
    // A bar 0.3 m from the camera across the line of sight to ObjectM.
    const Eigen::Vector3d at = truth_.left_T_m.translation();
    const double z = 0.3;
    occluder = synth::make_pose(at.x() * z / at.z(), at.y() * z / at.z(), z,
                                synth::rotation_deg(10, {0, 0, 1}));
  }
  // The exposure's time: when the pose was taken, before the render.
  truth_.capture_ns = wall_time_ns();
  scene_.render(poses_, occluder, 1.0, 0.0, writer_.published(), left_, right_);
  truth_.frame =
      writer_.publish(left_.data, right_.data, left_.step, truth_.capture_ns, truth_.capture_ns);
  return truth_;
}

}  // namespace vvs::cell
