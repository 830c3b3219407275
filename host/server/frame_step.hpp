#pragma once
// One camera frame of `vision-server run`, without threads or sockets: from a
// stereo pair and the hand's reported pose to the frame's record and the
// command to send. It owns what the run carries from frame to frame: the image
// cycle T (a moving average), the hand-agreement reference, ObjectF's velocity
// for the feed-forward, the settle window and the run's tallies. The pipeline
// (vision_pipeline.hpp) adds the threads, the link and the summary; tests call
// it frame by frame.
//
// Thread rule: the estimation thread only (it renders through the set-up's GL
// context). Not real-time. step() throws only what the estimator throws.

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "common/clock.hpp"
#include "host/pbvs/part_velocity.hpp"
#include "host/pbvs/taught_pose.hpp"
#include "host/server/cycle_average.hpp"
#include "host/server/frame_log.hpp"
#include "host/server/host_config.hpp"
#include "host/server/servo_gate.hpp"
#include "host/server/vision_setup.hpp"
#include "proto/vvs.pb.h"

namespace vvs::server {

// A command of `mode` for a frame captured at `capture_ns`; a HOLD or ENABLE
// carries no displacement whatever `dp` and `dw` are.
vvs::v1::Envelope make_command(std::uint64_t sequence, vvs::v1::CommandMode mode,
                               std::int64_t capture_ns, double cycle_s, const Eigen::Vector3d& dp,
                               const Eigen::Vector3d& dw, bool tracking, int iterations);
// ENABLE or HOLD stamped now: no displacement, no estimate behind it.
vvs::v1::Envelope still_command(std::uint64_t sequence, vvs::v1::CommandMode mode, double cycle_s);

// What the run's summary reports, kept up to date frame by frame.
struct StepTally {
  std::uint64_t frames = 0, servo = 0, camera_timeouts = 0;
  std::map<HoldReason, std::uint64_t> holds;
  Eigen::Vector3d commanded = Eigen::Vector3d::Zero();  // the sum of the SERVO steps (m)
  Eigen::Matrix<double, 6, 1> last_error = Eigen::Matrix<double, 6, 1>::Zero();  // of a SERVO
  int settled_run = 0;  // SERVO frames settled in a row
  std::vector<double> estimate_ms, latency_ms, cycle_ms;
};

class FrameStep {
 public:
  // `setup`'s estimator must have been started on both parts. `clock` stamps
  // the image cycles (monotonic; virtual in tests). `nominal_cycle_s` is T
  // before the first measured cycle and, for a paced source, its floor.
  // `until_settled` N > 0: settled() once the mean error of the last N SERVO
  // frames is within the settle tolerances.
  FrameStep(const host::VisionConfig& config, VisionSetup& setup, pbvs::TaughtPose taught,
            Clock& clock, double nominal_cycle_s, int until_settled = 0);

  // Estimates both parts in `frame`, gates the estimates and T, applies the
  // PBVS law. `base_T_hand`: the hand in the controller's newest telemetry
  // (none: not reported yet). The record is valid until the next call.
  const FrameRecord& step(const capture::StereoFrame& frame,
                          const std::optional<Eigen::Isometry3d>& base_T_hand);
  // No pair within the camera timeout: a camera-lost hold is counted, T
  // restarts from its last value when frames return, and ObjectF's motion is
  // not extrapolated across the gap.
  void camera_gap();

  // The command for the last record: SERVO with its displacement, or HOLD.
  vvs::v1::Envelope command(std::uint64_t sequence) const;
  // T for a command sent now.
  double image_cycle_s() const;
  bool settled() const { return window_settled_; }
  const StepTally& tally() const { return tally_; }
  // The undistorted pair and the estimates of the last step (for the overlay).
  const cv::Mat& left() const { return left_; }
  const cv::Mat& right() const { return right_; }
  const std::vector<estimate::PartEstimate>& estimates() const { return est_; }

 private:
  void predict(const std::optional<Eigen::Isometry3d>& left_T_hand, std::int64_t capture_ns);
  void gate_frame(const std::optional<Eigen::Isometry3d>& left_T_hand);
  void apply_law();
  void update_settle_window();
  void record_truth(int sequence_frame);
  void count();

  const host::VisionConfig& v_;
  VisionSetup& setup_;
  const pbvs::TaughtPose taught_;
  Clock& clock_;
  const double nominal_cycle_s_;
  const GateLimits limits_;
  const CycleLimits cycle_limits_;
  const bool held_by_hand_, feed_forward_;

  server::CycleAverage cycle_;
  bool cycle_holding_ = false;
  HoldReason cycle_hold_ = HoldReason::none;
  HandAgreement hand_agreement_;
  pbvs::PartVelocity f_velocity_;
  std::optional<Eigen::Isometry3d> hand_at_last_frame_;
  // The settle window: a ring of the last SERVO frames' errors.
  std::vector<Eigen::Matrix<double, 6, 1>> recent_;
  std::size_t recent_n_ = 0, recent_next_ = 0;
  const int until_settled_;
  bool window_settled_ = false;

  cv::Mat left_, right_;
  std::vector<estimate::PartEstimate> est_;
  FrameRecord rec_;
  StepTally tally_;
};

}  // namespace vvs::server
