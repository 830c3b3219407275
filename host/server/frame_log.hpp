#pragma once
// The per-frame telemetry CSV of `vision-server run`: both parts' poses (left
// camera frame, mm and roll/pitch/yaw deg), tracking, iterations and
// uncertainty, the PBVS error and the command sent, T, the estimate's time
// and the capture-to-send latency; with the error against ground truth when
// the source is a recorded sequence that has it. Not real-time (file I/O).

#include <cstdio>
#include <filesystem>
#include <optional>

#include <Eigen/Core>

#include "host/estimate/stereo_estimator.hpp"
#include "host/estimate/track_report.hpp"
#include "host/server/servo_gate.hpp"

namespace vvs::server {

struct FrameRecord {
  std::uint64_t frame = 0;  // the pipeline's count
  int sequence_frame = -1;
  std::int64_t capture_time_ns = 0;
  const char* mode = "";  // SERVO or HOLD
  HoldReason hold = HoldReason::none;
  bool settled = false;
  double cycle_s = 0, estimate_s = 0, latency_s = 0;
  const estimate::PartEstimate* parts[2] = {nullptr, nullptr};
  Eigen::Matrix<double, 6, 1> error = Eigen::Matrix<double, 6, 1>::Zero();  // e: m, rad
  Eigen::Vector3d dp = Eigen::Vector3d::Zero(), dw = Eigen::Vector3d::Zero();
  std::optional<estimate::PoseError> truth_error[2];
  std::optional<double> hand_disagreement_m;  // HandAgreement, where checked
};

class FrameLog {
 public:
  explicit FrameLog(const std::filesystem::path& file);  // empty: writes nothing
  ~FrameLog();
  FrameLog(const FrameLog&) = delete;
  FrameLog& operator=(const FrameLog&) = delete;
  void write(const FrameRecord& r);

 private:
  std::FILE* file_ = nullptr;
};

}  // namespace vvs::server
