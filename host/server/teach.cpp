#include "host/server/teach.hpp"

#include <chrono>
#include <cstdio>
#include <ctime>
#include <numbers>

#include <opencv2/imgcodecs.hpp>

#include "common/atomic_file.hpp"
#include "common/units.hpp"
#include "host/estimate/track_report.hpp"
#include "host/parts/part_model.hpp"
#include "host/pbvs/pbvs_law.hpp"
#include "host/pbvs/taught_pose.hpp"
#include "host/server/controller_link.hpp"
#include "host/server/servo_gate.hpp"
#include "host/server/vision_setup.hpp"

namespace vvs::server {

using host::CameraConfig;
using host::OverlayConfig;
using host::PartConfig;
using host::VisionConfig;

namespace {

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

void write_png(const std::filesystem::path& file, const cv::Mat& image) {
  std::vector<std::uint8_t> png;
  if (!cv::imencode(".png", image, png)) throw std::runtime_error("cannot encode " + file.string());
  write_file_atomically(file,
                        std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

cv::Mat read_grey(const std::filesystem::path& file, const camera::Intrinsics& c) {
  cv::Mat m = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw std::runtime_error("cannot read image " + file.string());
  if (m.cols != c.width || m.rows != c.height)
    throw std::runtime_error(file.string() + ": " + std::to_string(m.cols) + "x" +
                             std::to_string(m.rows) + ", the calibration is " +
                             std::to_string(c.width) + "x" + std::to_string(c.height));
  return m;
}

}  // namespace

int teach(const host::HostConfig& config, const proto::Link* link, const TeachOptions& options) {
  const host::VisionConfig& v = *config.vision;
  if (options.goal) {
    const auto& g = *options.goal;
    pbvs::TaughtPose t;
    t.object_m = parts::load_part(v.m.description).name;
    t.object_f = parts::load_part(v.f.description).name;
    t.f_T_m.translation() = Eigen::Vector3d(g[0], g[1], g[2]) * 1e-3;
    t.f_T_m.linear() = pbvs::from_rpy(Eigen::Vector3d(g[3], g[4], g[5]) / vvs::kDegPerRad);
    t.taught_at = utc_now();
    const std::filesystem::path out = options.out.empty() ? v.pbvs.taught_pose : options.out;
    pbvs::save_taught_pose(out, t);
    std::printf(
        "vision-server teach: stored %s: %s in %s's frame: position_mm=[%.3f, %.3f, %.3f] "
        "rpy_deg=[%.3f, %.3f, %.3f] (given)\n",
        out.c_str(), t.object_m.c_str(), t.object_f.c_str(), g[0], g[1], g[2], g[3], g[4], g[5]);
    return 0;
  }
  const bool from_files = !options.left_image.empty();
  if (from_files != !options.right_image.empty())
    throw std::invalid_argument("teach: give both --left and --right, or neither");
  VisionSetup setup = set_up(v, !from_files);
  const std::filesystem::path out = options.out.empty() ? v.pbvs.taught_pose : options.out;

  capture::StereoFrame frame;
  if (from_files) {
    frame.left = read_grey(options.left_image, setup.rig.left);
    frame.right = read_grey(options.right_image, setup.rig.right);
  } else {
    const auto st = setup.source->read(frame, static_cast<int>(v.cameras.timeout_s * 1e3));
    if (st != capture::ReadStatus::frame)
      throw std::runtime_error(
          "no stereo pair from " + setup.source->describe() +
          (st == capture::ReadStatus::failed ? ": " + setup.source->error() : std::string()));
  }

  std::unique_ptr<ControllerLink> ctl;
  if (v.m.initial == PartConfig::Initial::hand) {
    if (link == nullptr)
      throw std::runtime_error("teach: ObjectM starts at the hand: needs the link");
    ctl = std::make_unique<ControllerLink>(*link, std::filesystem::path{});
    if (!ctl->wait([](const ControllerStatus& s) { return s.seen; }, 2.0))
      throw std::runtime_error("teach: no telemetry from the controller at " +
                               link->peer.to_string() + " (the hand's pose is needed)");
  }
  for (int i = 0; i < 2; ++i)
    setup.estimator->start(i, initial_pose(v, setup, i, ctl ? reported_hand(*ctl) : std::nullopt));

  cv::Mat left, right;
  undistort(setup, frame, left, right);
  std::vector<estimate::PartEstimate> est;
  for (int k = 0; k < options.passes; ++k) setup.estimator->track(left, right, est);
  const GateLimits limits{v.pbvs.max_position_std_m, v.pbvs.max_rotation_std_rad};
  if (const HoldReason why = gate(est[0], est[1], limits); why != HoldReason::none) {
    std::fprintf(stderr, "vision-server teach: refused (%s); %s is unchanged\n", to_string(why),
                 out.c_str());
    return 1;
  }

  pbvs::TaughtPose t;
  t.object_m = setup.parts[0].name;
  t.object_f = setup.parts[1].name;
  t.f_T_m = est[1].camera_T_part.inverse() * est[0].camera_T_part;
  t.taught_at = utc_now();
  const std::string stem = out.stem().string();
  t.left_image = stem + "-left.png";
  t.right_image = stem + "-right.png";
  const auto dir = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
  write_png(dir / t.left_image, frame.left);  // as the camera gave them (distorted)
  write_png(dir / t.right_image, frame.right);
  pbvs::save_taught_pose(out, t);

  const Eigen::Vector3d p = t.f_T_m.translation() * 1e3;
  const Eigen::Vector3d a = pbvs::rpy(t.f_T_m.linear()) * vvs::kDegPerRad;
  std::printf(
      "vision-server teach: stored %s: %s in %s's frame: position_mm=[%.3f, %.3f, %.3f] "
      "rpy_deg=[%.3f, %.3f, %.3f] std_mm=[%.4f, %.4f] std_deg=[%.4f, %.4f]",
      out.c_str(), t.object_m.c_str(), t.object_f.c_str(), p.x(), p.y(), p.z(), a.x(), a.y(), a.z(),
      est[0].position_std() * 1e3, est[1].position_std() * 1e3,
      est[0].rotation_std() * vvs::kDegPerRad, est[1].rotation_std() * vvs::kDegPerRad);
  capture::FrameTruth truth;
  if (!from_files && setup.sequence && frame.sequence_frame >= 0 &&
      setup.sequence->truth(frame.sequence_frame, truth)) {
    const auto& x = truth.camera_T_part;
    const auto m = static_cast<std::size_t>(setup.sequence->part_index(t.object_m));
    const auto f = static_cast<std::size_t>(setup.sequence->part_index(t.object_f));
    const auto err = estimate::pose_error(t.f_T_m, x[f].inverse() * x[m]);
    std::printf(" truth_error_mm=%.4f truth_error_deg=%.4f", err.translation_m.norm() * 1e3,
                err.rotation_rad.norm() * vvs::kDegPerRad);
  }
  std::printf("\n");
  return 0;
}

}  // namespace vvs::server
