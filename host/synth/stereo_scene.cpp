#include "host/synth/stereo_scene.hpp"

#include <numbers>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace vvs::synth {
namespace {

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

Eigen::Isometry3d make_pose(double x, double y, double z, const Eigen::Matrix3d& r) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r;
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

Eigen::Matrix3d rotation_deg(double angle_deg, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle_deg * std::numbers::pi / 180, axis.normalized())
      .toRotationMatrix();
}

StereoScene::StereoScene(render::GlContext& ctx, const camera::StereoCalibration& rig,
                         const SceneLook& look)
    : rig_(rig),
      look_(look),
      left_(ctx, rig.left.scaled(look.supersample), 1, 0.02, 5.0),
      right_(ctx, rig.right.scaled(look.supersample), 1, 0.02, 5.0) {
  if (look.supersample < 1 || look.supersample > 8)
    throw std::invalid_argument("StereoScene: supersample must be 1..8");
  if (look.noise_left < 0 || look.noise_right < 0 || look.blur_sigma < 0)
    throw std::invalid_argument("StereoScene: noise and blur must be >= 0");
  left_.set_shading(look.shading);
  render::Shading right = look.shading;
  right.light_direction = rig.right_T_left.linear() * look.shading.light_direction;
  right_.set_shading(right);
  const auto add = [&](const parts::Mesh& m) {
    const int a = left_.add_part(m);
    if (right_.add_part(m) != a) throw std::logic_error("StereoScene: renderer ids differ");
    return a;
  };
  if (look.background) background_ = add(quad(3.0, 3.0, background_texture(look.seed), {1, 1, 1}));
  if (look.occluder) occluder_ = add(box(0.012, 0.4, 0.004, {0.25f, 0.25f, 0.27f}));
}

int StereoScene::add_part(const parts::Mesh& part) {
  parts::Mesh uniform;
  if (look_.untextured && !part.texture.empty()) {
    uniform = part;
    const cv::Scalar mean = cv::mean(part.texture);  // RGB
    uniform.base_color =
        Eigen::Vector3f(static_cast<float>(mean[0] / 255), static_cast<float>(mean[1] / 255),
                        static_cast<float>(mean[2] / 255));
    uniform.texture.release();
    uniform.uvs.clear();
  }
  const parts::Mesh& mesh = uniform.positions.empty() ? part : uniform;
  const int a = left_.add_part(mesh);
  if (right_.add_part(mesh) != a) throw std::logic_error("StereoScene: renderer ids differ");
  ids_.push_back(a);
  return static_cast<int>(ids_.size()) - 1;
}

void StereoScene::render(const std::vector<Eigen::Isometry3d>& left_T_part,
                         const std::optional<Eigen::Isometry3d>& left_T_occluder, double gain,
                         double bias, std::uint64_t frame, cv::Mat& left, cv::Mat& right) {
  if (left_T_part.size() != ids_.size())
    throw std::invalid_argument("StereoScene::render: one pose per part");
  if (left_T_occluder && occluder_ < 0)
    throw std::invalid_argument("StereoScene::render: the scene has no occluder");
  for (int c = 0; c < 2; ++c) {
    const Eigen::Isometry3d to_camera = c == 0 ? Eigen::Isometry3d::Identity() : rig_.right_T_left;
    items_.clear();
    for (std::size_t i = 0; i < ids_.size(); ++i)
      items_.push_back({ids_[i], to_camera * left_T_part[i]});
    if (background_ >= 0)
      items_.push_back(
          {background_, to_camera * make_pose(0, 0, 0.9, Eigen::Matrix3d::Identity())});
    if (left_T_occluder) items_.push_back({occluder_, to_camera * *left_T_occluder});
    render::PartRenderer& r = c == 0 ? left_ : right_;
    r.render(items_);
    const camera::Intrinsics& cam = c == 0 ? rig_.left : rig_.right;
    if (look_.supersample > 1) {
      r.read_intensity(fine_);
      cv::resize(fine_, grey_, cv::Size(cam.width, cam.height), 0, 0, cv::INTER_AREA);
    } else {
      r.read_intensity(grey_);
    }
    if (look_.blur_sigma > 0) cv::GaussianBlur(grey_, grey_, cv::Size(), look_.blur_sigma);
    grey_.convertTo(noisy_, CV_32F, gain, bias);
    const double sigma = c == 0 ? look_.noise_left : look_.noise_right;
    if (sigma > 0) {
      cv::RNG rng(look_.seed * 1000003 + frame * 2 + static_cast<std::uint64_t>(c));
      noise_.create(noisy_.size(), CV_32F);
      rng.fill(noise_, cv::RNG::NORMAL, 0, sigma);
      noisy_ += noise_;
    }
    noisy_.convertTo(c == 0 ? left : right, CV_8U);  // rounds and saturates
  }
}

}  // namespace vvs::synth
