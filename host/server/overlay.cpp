#include "host/server/overlay.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace vvs::server {

using host::CameraConfig;
using host::OverlayConfig;
using host::PartConfig;
using host::VisionConfig;

namespace {
bool has_display() {
  const char* x = std::getenv("DISPLAY");
  const char* w = std::getenv("WAYLAND_DISPLAY");
  return (x != nullptr && *x != '\0') || (w != nullptr && *w != '\0');
}
}  // namespace

Overlay::Overlay(const host::OverlayConfig& config, render::GlContext& gl,
                 const camera::StereoCalibration& rig, const std::vector<parts::Mesh>& meshes)
    : config_(config), rig_(rig) {
  using M = OverlayConfig::Mode;
  window_ = config.mode == M::window || (config.mode == M::automatic && has_display());
  if (config.mode == M::window && !has_display())
    throw std::runtime_error("overlay: mode window, but there is no display (DISPLAY is unset)");
  if (!window_ && config.mode == M::automatic) config_.mode = M::images;
  if (config_.mode == M::images) std::filesystem::create_directories(config_.path);
  if (config_.mode == M::video) {
    const cv::Size size(rig.left.width + rig.right.width,
                        std::max(rig.left.height, rig.right.height));
    if (!video_.open(config_.path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25, size))
      throw std::runtime_error("overlay: cannot write video " + config_.path.string());
  }
  renderer_[0] = std::make_unique<render::PartRenderer>(gl, rig.left, 1);
  renderer_[1] = std::make_unique<render::PartRenderer>(gl, rig.right, 1);
  for (auto& r : renderer_)
    for (const auto& m : meshes) r->add_part(m);
}

std::string Overlay::describe() const {
  if (window_) return "a window";
  if (config_.mode == OverlayConfig::Mode::video) return "video " + config_.path.string();
  return "images in " + config_.path.string();
}

void Overlay::outline(render::PartRenderer& r, const std::vector<render::SceneItem>& scene,
                      const std::vector<estimate::PartEstimate>& estimates, const cv::Mat& grey,
                      cv::Mat& out) {
  cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
  r.render(scene);
  r.read_mask(mask_);
  static const cv::Scalar kTracked[2] = {{0, 220, 0}, {230, 200, 0}};
  std::vector<std::vector<cv::Point>> contours;
  for (std::size_t i = 0; i < scene.size(); ++i) {
    contours.clear();
    cv::findContours(mask_ == static_cast<int>(i + 1), contours, cv::RETR_EXTERNAL,
                     cv::CHAIN_APPROX_SIMPLE);
    const bool tracked = i < estimates.size() && estimates[i].tracked;
    cv::drawContours(out, contours, -1, tracked ? kTracked[i % 2] : cv::Scalar(0, 0, 255), 1,
                     cv::LINE_AA);
  }
}

void Overlay::draw(std::uint64_t frame, const cv::Mat& left, const cv::Mat& right,
                   const std::vector<estimate::PartEstimate>& estimates,
                   const std::string& caption) {
  if (config_.mode == OverlayConfig::Mode::off || frame % static_cast<std::uint64_t>(config_.every))
    return;
  std::vector<render::SceneItem> scene;
  for (std::size_t i = 0; i < estimates.size(); ++i)
    scene.push_back({static_cast<int>(i), estimates[i].camera_T_part});
  outline(*renderer_[0], scene, estimates, left, side_[0]);
  for (auto& item : scene) item.camera_T_part = rig_.right_T_left * item.camera_T_part;
  outline(*renderer_[1], scene, estimates, right, side_[1]);
  cv::hconcat(side_[0], side_[1], canvas_);
  cv::putText(canvas_, caption, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255}, 1,
              cv::LINE_AA);
  if (window_) {
    cv::imshow("vision-server", canvas_);
    cv::waitKey(1);
  } else if (config_.mode == OverlayConfig::Mode::video) {
    video_.write(canvas_);
  } else {
    char name[32];
    std::snprintf(name, sizeof name, "%06llu.png", static_cast<unsigned long long>(frame));
    if (!cv::imwrite((config_.path / name).string(), canvas_))
      throw std::runtime_error("overlay: cannot write " + (config_.path / name).string());
  }
  ++written_;
}

}  // namespace vvs::server
