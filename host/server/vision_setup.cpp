#include "host/server/vision_setup.hpp"

#include <stdexcept>

#include "host/capture/sequence_source.hpp"
#include "host/capture/shm_source.hpp"
#include "host/capture/video_capture_source.hpp"
#include "host/server/controller_link.hpp"
#include "proto/eigen_convert.hpp"

namespace vvs::server {

using host::CameraConfig;
using host::OverlayConfig;
using host::PartConfig;
using host::VisionConfig;

std::unique_ptr<capture::CameraSource> open_camera_source(const host::CameraConfig& c, int width,
                                                          int height) {
  switch (c.kind) {
    case CameraConfig::Kind::sequence:
      return std::make_unique<capture::SequenceSource>(
          capture::SequenceSourceOptions{c.sequence, c.realtime, c.first, c.frames});
    case CameraConfig::Kind::video: {
      capture::VideoSourceOptions o;
      o.left = c.left;
      o.right = c.right;
      o.width = width;
      o.height = height;
      o.fps = c.fps;
      o.realtime = c.realtime;
      o.max_skew_ns = static_cast<std::int64_t>(c.max_skew_s * 1e9);
      return std::make_unique<capture::VideoCaptureSource>(o);
    }
    case CameraConfig::Kind::shared_memory:
      return std::make_unique<capture::ShmSource>(c.shared_memory, width, height);
  }
  throw std::logic_error("open_camera_source");
}

VisionSetup set_up(const host::VisionConfig& config, bool open_source) {
  VisionSetup s;
  s.rig = camera::load_stereo_calibration(config.calibration);
  s.parts.push_back(parts::load_part(config.m.description));
  s.parts.push_back(parts::load_part(config.f.description));
  render::GlContextOptions gl;
  gl.platform = render::parse_egl_platform(config.egl_platform);
  s.gl = std::make_unique<render::GlContext>(gl);
  const std::vector<parts::Mesh> meshes{s.parts[0].mesh, s.parts[1].mesh};
  s.estimator = estimate::make_estimator(config.estimator, *s.gl, s.rig, meshes);
  s.undistort[0] = std::make_unique<camera::Undistorter>(s.rig.left);
  s.undistort[1] = std::make_unique<camera::Undistorter>(s.rig.right);
  if (config.cameras.kind == CameraConfig::Kind::sequence) {
    s.sequence.emplace(config.cameras.sequence);
    for (int i = 0; i < 2; ++i) {
      const auto& name = s.parts[static_cast<std::size_t>(i)].name;
      if (s.sequence->part_index(name) < 0)
        throw std::runtime_error(config.cameras.sequence.string() +
                                 ": the sequence shows no part '" + name + "'");
    }
  }
  if (open_source)
    s.source = open_camera_source(config.cameras, s.rig.left.width, s.rig.left.height);
  return s;
}

std::optional<Eigen::Isometry3d> reported_hand(const ControllerLink& link) {
  const auto st = link.status();
  if (!st.seen) return std::nullopt;
  return proto::to_eigen(st.latest.hand());
}

Eigen::Isometry3d initial_pose(const host::VisionConfig& config, const VisionSetup& setup,
                               int index, const std::optional<Eigen::Isometry3d>& base_T_hand) {
  const PartConfig& p = index == 0 ? config.m : config.f;
  switch (p.initial) {
    case PartConfig::Initial::pose:
      return p.left_T_part;
    case PartConfig::Initial::base_pose:
      return config.pbvs.base_T_left.inverse() * p.base_T_part;
    case PartConfig::Initial::sequence_truth: {
      capture::FrameTruth truth;
      if (!setup.sequence || !setup.sequence->truth(config.cameras.first, truth))
        throw std::runtime_error("frame " + std::to_string(config.cameras.first) +
                                 " of the sequence has no ground truth to start from");
      const int k = setup.sequence->part_index(setup.parts[static_cast<std::size_t>(index)].name);
      return truth.camera_T_part[static_cast<std::size_t>(k)];
    }
    case PartConfig::Initial::hand:
      if (!base_T_hand)
        throw std::runtime_error(
            "ObjectM starts at the hand, but the controller has reported no hand pose");
      return config.pbvs.base_T_left.inverse() * *base_T_hand * config.pbvs.hand_T_m;
  }
  throw std::logic_error("initial_pose");
}

void undistort(const VisionSetup& setup, const capture::StereoFrame& in, cv::Mat& left,
               cv::Mat& right) {
  setup.undistort[0]->apply(in.left, left);
  setup.undistort[1]->apply(in.right, right);
}

}  // namespace vvs::server
