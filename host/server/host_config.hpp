#pragma once
// vision-server's configuration, read strictly from YAML (see
// bringup/config/vision-server.yaml for every key with its range). Set-up only.

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "host/estimate/estimator_config.hpp"
#include "host/pbvs/pbvs_law.hpp"
#include "proto/link_config.hpp"

namespace vvs::host {

// A scripted command stream instead of the camera pipeline, a link check for
// bring-up: constant steps at a jittered cycle.
struct TestStreamConfig {
  int commands = 100;
  double cycle_s = 0.010;
  double jitter = 0.5;  // fraction of the cycle, uniform in ±jitter·cycle
  std::array<double, 3> step_m{0.0001, -0.00005, 0.00002};
  std::array<double, 3> step_rad{0.0, 0.0, 0.0001};
  double ack_timeout_s = 2.0;
};

// Where the stereo pairs come from (host/capture/).
struct CameraConfig {
  enum class Kind { sequence, video, shared_memory };
  Kind kind = Kind::sequence;
  std::filesystem::path sequence;  // sequence: a folder as vvs-synth writes it
  std::string left, right;         // video: device, file or printf pattern each
  std::string shared_memory;       // shared_memory: the frame object's name
  double fps = 25;                 // recorded video streams' frame rate
  bool realtime = true;            // recorded sources: pace at their frame rate
  double max_skew_s = 0.005;       // live cameras: pairs further apart are dropped
  double timeout_s = 1.0;          // no pair for this long: the camera is lost (hold)
  int first = 0, frames = 0;       // recorded sources: first frame, how many (0: all)
};

// A part and where its tracking starts.
struct PartConfig {
  enum class Initial { pose, base_pose, sequence_truth, hand };
  std::filesystem::path description;  // hw/models/parts/*.yaml
  Initial initial = Initial::pose;
  Eigen::Isometry3d left_T_part = Eigen::Isometry3d::Identity();  // pose: in Σ_L
  Eigen::Isometry3d base_T_part = Eigen::Isometry3d::Identity();  // base_pose: a fixture's pose
};

struct PbvsConfig {
  pbvs::PbvsParameters law;  // gain, R_L (from base_T_left), orientation mode
  Eigen::Isometry3d base_T_left = Eigen::Isometry3d::Identity();  // camera-to-base
  Eigen::Isometry3d hand_T_m = Eigen::Isometry3d::Identity();     // the grasp: T_M^H
  std::filesystem::path taught_pose;                              // vision-server teach writes it
  double max_step_m = 0.005, max_step_rad = 0.02;  // per command; keep below the controller's
  double max_position_std_m = 0.001, max_rotation_std_rad = 0.01;  // gate: above, hold
  double settle_m = 0.0001, settle_rad = 0.001;                    // |e| below both: settled
  int cycle_window = 10;  // T: moving average of this many cycles
  // The controller's limits on T (control.min/max_image_cycle_ms): a T below the
  // minimum is sent as the minimum, a frame whose T is above the maximum holds.
  double min_image_cycle_s = 0.001, max_image_cycle_s = 0.200;
  // ObjectM's estimated motion may differ from the hand's reported motion by
  // this much before the gate holds (0: not checked, for parts not in a hand).
  double max_hand_disagreement_m = 0.005;
  // Feed-forward of ObjectF's motion (0: off): its velocity from the estimates,
  // smoothed with this time constant, moves the goal over the next image cycle
  // in the command and predicts ObjectF's next pose for the estimator, while
  // it is faster than either bound.
  double feed_forward_tau_s = 0;
  double feed_forward_min_m_s = 0.001, feed_forward_min_rad_s = 0.0087;
};

struct OverlayConfig {
  enum class Mode { off, automatic, window, images, video };
  Mode mode = Mode::off;
  std::filesystem::path path;  // images: a folder; video: an .avi file (MJPG)
  int every = 1;               // draw every n-th frame
};

// The camera pipeline (`vision-server run` and `teach`).
struct VisionConfig {
  std::filesystem::path calibration;  // OpenCV FileStorage stereo calibration
  CameraConfig cameras;
  PartConfig m, f;                      // ObjectM (held by the hand), ObjectF
  estimate::EstimatorConfig estimator;  // method and settings
  PbvsConfig pbvs;
  OverlayConfig overlay;
  std::filesystem::path frames_csv, controller_csv;  // empty: not written
  std::string egl_platform = "auto";
};

struct HostConfig {
  proto::LinkConfig link;
  std::optional<TestStreamConfig> test_stream;
  std::optional<VisionConfig> vision;
  std::string log_level = "info";
};

// Throws vvs::ConfigError naming the file, key and allowed range.
HostConfig load_host_config(const std::filesystem::path& file);

}  // namespace vvs::host
