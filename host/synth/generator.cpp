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

namespace vvs::synth {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

Eigen::Isometry3d pose(double x, double y, double z, const Eigen::Matrix3d& r) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r;
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

Eigen::Matrix3d rot(double angle_deg, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle_deg * kDeg, axis.normalized()).toRotationMatrix();
}

// A flat quad of `w` x `h` metres in its own xy plane (normal -z, towards a
// camera looking along +z), with `texture`.
parts::Mesh quad(double w, double h, cv::Mat texture, const Eigen::Vector3f& color) {
  parts::Mesh m;
  const auto hw = static_cast<float>(w / 2), hh = static_cast<float>(h / 2);
  m.positions = {{-hw, -hh, 0}, {hw, -hh, 0}, {hw, hh, 0}, {-hw, hh, 0}};
  m.normals.assign(4, Eigen::Vector3f(0, 0, -1));
  if (!texture.empty()) m.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  m.indices = {0, 1, 2, 0, 2, 3};
  m.texture = std::move(texture);
  m.base_color = color;
  for (const auto& p : m.positions) m.bounds.extend(p);
  return m;
}

// A box of the given size centred on its origin.
parts::Mesh box(double sx, double sy, double sz, const Eigen::Vector3f& color) {
  parts::Mesh m;
  const Eigen::Vector3f h(static_cast<float>(sx / 2), static_cast<float>(sy / 2),
                          static_cast<float>(sz / 2));
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = static_cast<float>(sign);
      const Eigen::Vector3f a = Eigen::Vector3f::Unit((axis + 1) % 3).cwiseProduct(h);
      const Eigen::Vector3f b = Eigen::Vector3f::Unit((axis + 2) % 3).cwiseProduct(h);
      const Eigen::Vector3f c = n.cwiseProduct(h);
      const auto base = static_cast<std::uint32_t>(m.positions.size());
      for (const Eigen::Vector3f& p : {Eigen::Vector3f(c - a - b), Eigen::Vector3f(c + a - b),
                                       Eigen::Vector3f(c + a + b), Eigen::Vector3f(c - a + b)}) {
        m.positions.push_back(p);
        m.normals.push_back(n);
        m.bounds.extend(p);
      }
      for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + i);
    }
  }
  m.base_color = color;
  return m;
}

// Low-contrast blotches at several scales (a bench top, a wall): texture for
// the background, deterministic for the seed.
cv::Mat background_texture(std::uint64_t seed) {
  cv::RNG rng(seed * 7919 + 17);
  cv::Mat acc(512, 512, CV_32FC3, cv::Scalar(0.42, 0.40, 0.36));
  for (int cells : {6, 20, 64}) {
    cv::Mat coarse(cells, cells, CV_32FC3);
    rng.fill(coarse, cv::RNG::NORMAL, 0, 0.08);
    cv::Mat up;
    cv::resize(coarse, up, acc.size(), 0, 0, cv::INTER_CUBIC);
    acc += up;
  }
  cv::Mat out;
  acc.convertTo(out, CV_8UC3, 255);
  return out;
}

}  // namespace

struct Generator::Impl {
  render::PartRenderer left, right;
  std::vector<int> ids;  // renderer id of each sequence part
  std::vector<Eigen::Isometry3d> base;
  std::vector<bool> moving;
  int background = -1, occluder = -1;
  cv::Mat fine, grey, noisy, noise;
  Impl(render::GlContext& ctx, const camera::StereoCalibration& rig, int s)
      : left(ctx, rig.left.scaled(s), 1, 0.02, 5.0),
        right(ctx, rig.right.scaled(s), 1, 0.02, 5.0) {}
  int add(const parts::Mesh& m) {
    const int a = left.add_part(m);
    const int b = right.add_part(m);
    if (a != b) throw std::logic_error("Generator: renderer ids differ");
    return a;
  }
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
  if (spec.supersample < 1 || spec.supersample > 8)
    throw std::invalid_argument("Generator: supersample must be 1..8");
  impl_ = std::make_unique<Impl>(ctx, rig_, spec.supersample);
  const bool approach = spec.motion == "approach";
  const auto add_part = [&](const char* name, const char* role, const Eigen::Isometry3d& at) {
    const auto file = std::filesystem::absolute(spec.parts_dir / (std::string(name) + ".yaml"));
    info_.parts.push_back({name, file, role});
    impl_->ids.push_back(impl_->add(parts::load_part(file).mesh));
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
  if (spec.background)
    impl_->background = impl_->add(quad(3.0, 3.0, background_texture(spec.seed), {1, 1, 1}));
  if (spec.occlusion) impl_->occluder = impl_->add(box(0.012, 0.4, 0.004, {0.25f, 0.25f, 0.27f}));
}

Generator::~Generator() = default;

FrameTruth Generator::truth(int k) const {
  FrameTruth t;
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
  std::vector<render::SceneItem> scene;
  for (std::size_t i = 0; i < impl_->ids.size(); ++i)
    scene.push_back({impl_->ids[i], out.truth.camera_T_part[i]});
  if (impl_->background >= 0)
    scene.push_back({impl_->background, pose(0, 0, 0.9, Eigen::Matrix3d::Identity())});
  // Progress through the middle third of the sequence (illumination, occluder).
  const double third = std::clamp((3.0 * k / std::max(1, info_.frames - 1)) - 1.0, 0.0, 1.0);
  if (impl_->occluder >= 0 && third > 0 && third < 1) {
    // A bar 0.3 m from the camera sweeping across the line of sight of the
    // first moving part, and tilted a little.
    std::size_t m = 0;
    while (m + 1 < impl_->moving.size() && !impl_->moving[m]) ++m;
    const Eigen::Vector3d at = out.truth.camera_T_part[m].translation();
    const double z = 0.3;
    const double sweep = (third - 0.5) * 0.08;  // ±40 mm at 0.3 m
    scene.push_back({impl_->occluder, pose(at.x() * z / at.z() + sweep, at.y() * z / at.z(), z,
                                           rot(10, {0, 0, 1}))});
  }
  double gain = 1, bias = 0;
  if (spec_.illumination_change) {
    const double s = third * third * (3 - 2 * third);
    gain = 1 - 0.3 * s;
    bias = 8 * s;
  }
  for (int c = 0; c < 2; ++c) {
    render::PartRenderer& r = c == 0 ? impl_->left : impl_->right;
    std::vector<render::SceneItem> items = scene;
    if (c == 1)
      for (auto& item : items) item.camera_T_part = rig_.right_T_left * item.camera_T_part;
    r.render(items);
    if (spec_.supersample > 1) {
      r.read_intensity(impl_->fine);
      const camera::Intrinsics& cam = c == 0 ? rig_.left : rig_.right;
      cv::resize(impl_->fine, impl_->grey, cv::Size(cam.width, cam.height), 0, 0, cv::INTER_AREA);
    } else {
      r.read_intensity(impl_->grey);
    }
    if (spec_.blur_sigma > 0)
      cv::GaussianBlur(impl_->grey, impl_->grey, cv::Size(), spec_.blur_sigma);
    impl_->grey.convertTo(impl_->noisy, CV_32F, gain, bias);
    const double sigma = c == 0 ? spec_.noise_left : spec_.noise_right;
    if (sigma > 0) {
      cv::RNG rng(spec_.seed * 1000003 + static_cast<std::uint64_t>(k) * 2 +
                  static_cast<std::uint64_t>(c));
      impl_->noise.create(impl_->noisy.size(), CV_32F);
      rng.fill(impl_->noise, cv::RNG::NORMAL, 0, sigma);
      impl_->noisy += impl_->noise;
    }
    impl_->noisy.convertTo(c == 0 ? out.left : out.right, CV_8U);  // rounds and saturates
  }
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
  SequenceInfo info = g.info();
  info.calibration = "rig.yaml";
  std::string csv = poses_csv_header();
  StereoFrame f;
  for (int k = 0; k < info.frames; ++k) {
    g.frame(k, f);
    if (!cv::imwrite(frame_path(dir, "left", k).string(), f.left) ||
        !cv::imwrite(frame_path(dir, "right", k).string(), f.right))
      throw std::runtime_error("cannot write the images of frame " + std::to_string(k) + " in " +
                               dir.string());
    csv += poses_csv_lines(info, f.truth);
    if (progress) progress(k, info.frames);
  }
  write_file_atomically(dir / "poses.csv", csv);
  write_sequence_yaml(dir, info);  // last: a sequence.yaml means a complete sequence
}

}  // namespace vvs::synth
