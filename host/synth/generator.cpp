#include "host/synth/generator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/atomic_file.hpp"
#include "host/synth/cao_writer.hpp"
#include "host/synth/motion.hpp"
#include "host/synth/stereo_scene.hpp"

namespace vvs::synth {
namespace {

Eigen::Isometry3d pose(double x, double y, double z, const Eigen::Matrix3d& r) {
  return make_pose(x, y, z, r);
}
Eigen::Matrix3d rot(double angle_deg, const Eigen::Vector3d& axis) {
  return rotation_deg(angle_deg, axis);
}

}  // namespace

struct Generator::Impl {
  StereoScene scene;
  std::vector<Eigen::Isometry3d> base;
  std::vector<bool> moving;
  std::vector<Eigen::Isometry3d> poses;
  Impl(render::GlContext& ctx, const camera::StereoCalibration& rig, const SceneLook& look)
      : scene(ctx, rig, look) {}
};

Generator::Generator(render::GlContext& ctx, const GeneratorSpec& spec) : spec_(spec) {
  if (spec.scene != "cd" && spec.scene != "plug-jack")
    throw std::invalid_argument("unknown scene '" + spec.scene + "' (cd, plug-jack)");
  const double duration = motion_duration(spec.motion);
  if (!(spec.fps > 0) || spec.frames < 0 || spec.noise_left < 0 || spec.noise_right < 0 ||
      spec.blur_sigma < 0)
    throw std::invalid_argument("Generator: fps > 0, frames >= 0, noise and blur >= 0");
  rig_ = camera::load_stereo_calibration(spec.calibration);
  info_.name = spec.scene + "-" + spec.motion;
  info_.motion = spec.motion;
  info_.fps = spec.fps;
  info_.frames =
      spec.frames > 0 ? spec.frames : static_cast<int>(std::lround(duration * spec.fps)) + 1;
  info_.noise_left = spec.noise_left;
  info_.noise_right = spec.noise_right;
  info_.illumination_change = spec.illumination_change;
  info_.occlusion = spec.occlusion;
  info_.calibration = std::filesystem::absolute(spec.calibration);
  SceneLook look;
  look.supersample = spec.supersample;
  look.noise_left = spec.noise_left;
  look.noise_right = spec.noise_right;
  look.blur_sigma = spec.blur_sigma;
  look.background = spec.background;
  look.occluder = spec.occlusion;
  look.seed = spec.seed;
  look.shading = spec.shading;
  look.untextured = spec.untextured;
  impl_ = std::make_unique<Impl>(ctx, rig_, look);
  const bool approach = spec.motion == "approach";
  const auto add_part = [&](const char* name, const char* role, const Eigen::Isometry3d& at) {
    const auto file = std::filesystem::absolute(spec.parts_dir / (std::string(name) + ".yaml"));
    info_.parts.push_back({name, file, role});
    impl_->scene.add_part(parts::load_part(file).mesh);
    impl_->base.push_back(at);
    impl_->moving.push_back(approach ? std::string(role) == "M" : std::string(role) == "F");
  };
  // Base poses: in front of the left camera where the verged right camera
  // sees them too; the faces the estimator needs turned towards the cameras.
  if (spec.scene == "cd") {
    // Label side (+z) towards the cameras, tilted; start so that the Table II
    // path stays in both images.
    add_part(
        "cd", "F",
        pose(0.055, 0.065, 0.55, rot(180, {1, 0, 0}) * rot(20, {0, 1, 0}) * rot(-15, {1, 0, 0})));
  } else {
    add_part("jack", "F", pose(0.02, 0.01, 0.5, rot(180, {1, 0, 0}) * rot(25, {0, 1, 0})));
    add_part(
        "plug", "M",
        pose(-0.035, -0.005, 0.47, rot(180, {1, 0, 0}) * rot(20, {0, 1, 0}) * rot(30, {1, 0, 0})));
  }
}

Generator::~Generator() = default;

capture::FrameTruth Generator::truth(int k) const {
  capture::FrameTruth t;
  t.frame = k;
  t.time_s = k / info_.fps;
  for (std::size_t i = 0; i < impl_->base.size(); ++i)
    t.camera_T_part.push_back(impl_->moving[i] ? motion_pose(spec_.motion, t.time_s, impl_->base[i])
                                               : impl_->base[i]);
  return t;
}

void Generator::frame(int k, StereoFrame& out) {
  if (k < 0 || k >= info_.frames)
    throw std::out_of_range("Generator::frame: frame " + std::to_string(k) + " of " +
                            std::to_string(info_.frames));
  out.truth = truth(k);
  // Progress through the middle third of the sequence (illumination, occluder).
  const double third = std::clamp((3.0 * k / std::max(1, info_.frames - 1)) - 1.0, 0.0, 1.0);
  std::optional<Eigen::Isometry3d> occluder;
  if (spec_.occlusion && third > 0 && third < 1) {
    // A bar 0.3 m from the camera sweeping across the line of sight of the
    // first moving part, and tilted a little.
    std::size_t m = 0;
    while (m + 1 < impl_->moving.size() && !impl_->moving[m]) ++m;
    const Eigen::Vector3d at = out.truth.camera_T_part[m].translation();
    const double z = 0.3;
    const double sweep = (third - 0.5) * 0.08;  // ±40 mm at 0.3 m
    occluder = pose(at.x() * z / at.z() + sweep, at.y() * z / at.z(), z, rot(10, {0, 0, 1}));
  }
  double gain = 1, bias = 0;
  if (spec_.illumination_change) {
    const double s = third * third * (3 - 2 * third);
    gain = 1 - 0.3 * s;
    bias = 8 * s;
  }
  impl_->scene.render(out.truth.camera_T_part, occluder, gain, bias, static_cast<std::uint64_t>(k),
                      out.left, out.right);
}

void write_sequence(render::GlContext& ctx, const GeneratorSpec& spec,
                    const std::filesystem::path& dir,
                    const std::function<void(int, int)>& progress) {
  Generator g(ctx, spec);
  std::filesystem::create_directories(dir / "left");
  std::filesystem::create_directories(dir / "right");
  std::filesystem::copy_file(spec.calibration, dir / "rig.yaml",
                             std::filesystem::copy_options::overwrite_existing);
  std::filesystem::create_directories(dir / "models");  // ViSP models, for the peer benchmark
  for (const auto& part : g.info().parts)
    write_cao(parts::load_part(part.description).mesh, dir / "models" / (part.name + ".cao"),
              part.name);
  capture::SequenceInfo info = g.info();
  info.calibration = "rig.yaml";
  std::string csv = capture::poses_csv_header();
  StereoFrame f;
  for (int k = 0; k < info.frames; ++k) {
    g.frame(k, f);
    if (!cv::imwrite(capture::frame_path(dir, "left", k).string(), f.left) ||
        !cv::imwrite(capture::frame_path(dir, "right", k).string(), f.right))
      throw std::runtime_error("cannot write the images of frame " + std::to_string(k) + " in " +
                               dir.string());
    csv += capture::poses_csv_lines(info, f.truth);
    if (progress) progress(k, info.frames);
  }
  write_file_atomically(dir / "poses.csv", csv);
  capture::write_sequence_yaml(dir, info);  // last: a sequence.yaml means a complete sequence
}

}  // namespace vvs::synth
