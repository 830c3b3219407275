#include "host/server/frame_step.hpp"

#include <algorithm>
#include <chrono>

#include <spdlog/spdlog.h>

#include "host/pbvs/pbvs_law.hpp"

namespace vvs::server {

namespace {

void set_vector(vvs::v1::Vector3* out, const Eigen::Vector3d& v) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

}  // namespace

vvs::v1::Envelope make_command(std::uint64_t sequence, vvs::v1::CommandMode mode,
                               std::int64_t capture_ns, double cycle_s, const Eigen::Vector3d& dp,
                               const Eigen::Vector3d& dw, bool tracking, int iterations) {
  vvs::v1::Envelope env;
  auto& c = *env.mutable_command();
  c.set_sequence(sequence);
  c.set_capture_time_ns(capture_ns);
  c.set_image_cycle_s(cycle_s);
  c.set_mode(mode);
  const bool moves = mode == vvs::v1::COMMAND_MODE_SERVO;
  set_vector(c.mutable_delta_position_m(), moves ? dp : Eigen::Vector3d::Zero());
  set_vector(c.mutable_delta_rotation_rad(), moves ? dw : Eigen::Vector3d::Zero());
  c.mutable_quality()->set_tracking(tracking);
  c.mutable_quality()->set_iterations(static_cast<std::uint32_t>(std::max(0, iterations)));
  return env;
}

vvs::v1::Envelope still_command(std::uint64_t sequence, vvs::v1::CommandMode mode, double cycle_s) {
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  return make_command(sequence, mode, wall_time_ns(), cycle_s, zero, zero, false, 0);
}

FrameStep::FrameStep(const host::VisionConfig& config, VisionSetup& setup, pbvs::TaughtPose taught,
                     Clock& clock, double nominal_cycle_s, int until_settled)
    : v_(config),
      setup_(setup),
      taught_(std::move(taught)),
      clock_(clock),
      nominal_cycle_s_(nominal_cycle_s),
      limits_{config.pbvs.max_position_std_m, config.pbvs.max_rotation_std_rad},
      cycle_limits_{config.pbvs.min_image_cycle_s, config.pbvs.max_image_cycle_s},
      held_by_hand_(config.m.initial == host::PartConfig::Initial::hand),
      feed_forward_(config.pbvs.feed_forward_tau_s > 0),
      cycle_(static_cast<std::size_t>(config.pbvs.cycle_window), nominal_cycle_s),
      f_velocity_(feed_forward_ ? config.pbvs.feed_forward_tau_s : 1.0),
      recent_(static_cast<std::size_t>(std::max(1, until_settled))),
      until_settled_(until_settled) {}

// A paced source's images cannot come faster than its frame rate: T is at
// least the nominal frame period. (Frames queued while the run started are
// estimated back to back: T was 6 ms for the first commands of a 25 frames/s
// camera, and the controller's watchdog, k·T, stopped the arm. Capture stamps
// are no floor: a stale first frame after a restart made T 202 ms, above the
// controller's limit.) A free-running recording is estimated as fast as it
// goes: T is that.
double FrameStep::image_cycle_s() const {
  return v_.cameras.realtime ? std::max(cycle_.seconds(), nominal_cycle_s_) : cycle_.seconds();
}

void FrameStep::camera_gap() {
  ++tally_.camera_timeouts;
  ++tally_.holds[HoldReason::camera_lost];
  cycle_ = server::CycleAverage(static_cast<std::size_t>(v_.pbvs.cycle_window), cycle_.seconds());
  f_velocity_.reset();
}

const FrameRecord& FrameStep::step(const capture::StereoFrame& frame,
                                   const std::optional<Eigen::Isometry3d>& base_T_hand) {
  undistort(setup_, frame, left_, right_);
  const auto t0 = std::chrono::steady_clock::now();
  // The hand in Σ_L, once per frame: the prediction and the agreement check
  // see the same telemetry.
  std::optional<Eigen::Isometry3d> left_T_hand;
  if (base_T_hand) left_T_hand = v_.pbvs.base_T_left.inverse() * *base_T_hand;
  predict(left_T_hand, frame.capture_time_ns());
  setup_.estimator->track(left_, right_, est_);
  const double estimate_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  cycle_.tick(clock_.now_ns());
  ++tally_.frames;

  rec_ = FrameRecord{};
  rec_.frame = tally_.frames;
  rec_.sequence_frame = frame.sequence_frame;
  rec_.capture_time_ns = frame.capture_time_ns();
  rec_.cycle_s = image_cycle_s();
  rec_.estimate_s = estimate_s;
  rec_.parts[0] = &est_[0];
  rec_.parts[1] = &est_[1];
  gate_frame(left_T_hand);
  apply_law();
  update_settle_window();
  rec_.latency_s = static_cast<double>(wall_time_ns() - rec_.capture_time_ns) * 1e-9;
  record_truth(frame.sequence_frame);
  count();
  return rec_;
}

// ObjectM moves with the hand: the hand's motion since the last frame is
// where the estimator starts (while the hand servoes at speed, the last
// estimate alone is up to 2 mm and 1 deg behind each frame). The agreement
// check then catches an estimate the images pull away from the hand; one the
// images do not move from the prediction is the tracker's correlation and
// inlier checks' business (it reports the part lost). A moving ObjectF: its
// next pose predicted from its velocity.
void FrameStep::predict(const std::optional<Eigen::Isometry3d>& left_T_hand,
                        std::int64_t capture_ns) {
  if (held_by_hand_ && left_T_hand) {
    if (hand_at_last_frame_)
      setup_.estimator->predict_motion(0, *left_T_hand * hand_at_last_frame_->inverse());
    hand_at_last_frame_ = left_T_hand;
  }
  if (feed_forward_ &&
      f_velocity_.moving(v_.pbvs.feed_forward_min_m_s, v_.pbvs.feed_forward_min_rad_s))
    setup_.estimator->predict_motion(
        1,
        f_velocity_.motion(static_cast<double>(capture_ns - f_velocity_.last_capture_ns()) * 1e-9));
}

// The quality gate, then ObjectM against the hand holding it; T's gate is
// applied after the law (a frame that holds for its estimates says so first).
void FrameStep::gate_frame(const std::optional<Eigen::Isometry3d>& left_T_hand) {
  // The controller refuses a SERVO whose T is outside its limits: such a frame
  // holds instead, until T is back within them.
  cycle_hold_ = cycle_gate(rec_.cycle_s, cycle_limits_);
  if ((cycle_hold_ != HoldReason::none) != cycle_holding_) {
    cycle_holding_ = !cycle_holding_;
    if (cycle_holding_)
      spdlog::warn("image cycle T {:.1f} ms above pbvs.max_image_cycle_ms ({:.0f} ms): holding",
                   rec_.cycle_s * 1e3, cycle_limits_.max_s * 1e3);
    else
      spdlog::info("image cycle T {:.1f} ms within pbvs.max_image_cycle_ms again",
                   rec_.cycle_s * 1e3);
  }
  rec_.hold = gate(est_[0], est_[1], limits_);
  if (rec_.hold == HoldReason::none && v_.pbvs.max_hand_disagreement_m > 0 && left_T_hand) {
    const Eigen::Vector3d from_hand = (*left_T_hand * v_.pbvs.hand_T_m).translation();
    rec_.hand_disagreement_m =
        hand_agreement_.update(est_[0].camera_T_part.translation(), from_hand);
    if (*rec_.hand_disagreement_m > v_.pbvs.max_hand_disagreement_m)
      rec_.hold = HoldReason::hand_disagrees;
  }
}

// The PBVS law on the estimates; a frame that still may move gets its step,
// with ObjectF's motion over the cycle fed forward, shortened to the limit.
void FrameStep::apply_law() {
  // T_M^H in Σ_L: the grasp's hand-to-object vector, turned with the hand's
  // orientation as the estimate of ObjectM gives it.
  pbvs::PbvsInput in;
  in.left_T_m = est_[0].camera_T_part;
  in.left_T_f = est_[1].camera_T_part;
  in.f_T_goal = taught_.f_T_m;
  const Eigen::Matrix3d left_R_hand = in.left_T_m.linear() * v_.pbvs.hand_T_m.linear().transpose();
  in.hand_to_m_left = left_R_hand * v_.pbvs.hand_T_m.translation();
  const pbvs::PbvsOutput out = pbvs::pbvs_step(v_.pbvs.law, in);
  rec_.error = out.error;
  if (rec_.hold == HoldReason::none && !(out.dp.allFinite() && out.dw.allFinite()))
    rec_.hold = HoldReason::not_finite;
  if (rec_.hold == HoldReason::none) rec_.hold = cycle_hold_;
  if (est_[1].tracked)
    f_velocity_.update(rec_.capture_time_ns, est_[1].camera_T_part);
  else
    f_velocity_.reset();
  if (rec_.hold != HoldReason::none) return;
  rec_.dp = out.dp;
  rec_.dw = out.dw;
  // The goal moves with ObjectF over the cycle this command runs for.
  if (feed_forward_ &&
      f_velocity_.moving(v_.pbvs.feed_forward_min_m_s, v_.pbvs.feed_forward_min_rad_s)) {
    const pbvs::PbvsOutput ff =
        pbvs::goal_feed_forward(v_.pbvs.law, in, f_velocity_.motion(rec_.cycle_s));
    rec_.dp += ff.dp;
    rec_.dw += ff.dw;
  }
  limit_step(rec_.dp, rec_.dw, v_.pbvs.max_step_m, v_.pbvs.max_step_rad);
  tally_.last_error = out.error;
  rec_.settled = server::settled(out.error, v_.pbvs.settle_m, v_.pbvs.settle_rad);
}

// At a tolerance near the estimates' noise, N single frames in a row within it
// are rare, and the mean is what the arm follows: the window's mean decides.
// A hold empties the window.
void FrameStep::update_settle_window() {
  tally_.settled_run = rec_.settled ? tally_.settled_run + 1 : 0;
  if (rec_.hold != HoldReason::none) {
    recent_n_ = 0;
    return;
  }
  const std::size_t window = recent_.size();
  recent_[recent_next_] = rec_.error;
  recent_next_ = (recent_next_ + 1) % window;
  recent_n_ = std::min(recent_n_ + 1, window);
  if (until_settled_ > 0 && recent_n_ == window) {
    Eigen::Matrix<double, 6, 1> mean = Eigen::Matrix<double, 6, 1>::Zero();
    for (const auto& e : recent_) mean += e;
    window_settled_ =
        server::settled(mean / static_cast<double>(window), v_.pbvs.settle_m, v_.pbvs.settle_rad);
    if (window_settled_) tally_.settled_run = until_settled_;  // the summary's settled_run=N
  }
}

void FrameStep::record_truth(int sequence_frame) {
  capture::FrameTruth truth;
  if (!setup_.sequence || sequence_frame < 0 || !setup_.sequence->truth(sequence_frame, truth))
    return;
  for (std::size_t i = 0; i < 2; ++i) {
    const int k = setup_.sequence->part_index(setup_.parts[i].name);
    rec_.truth_error[i] = estimate::pose_error(est_[i].camera_T_part,
                                               truth.camera_T_part[static_cast<std::size_t>(k)]);
  }
}

void FrameStep::count() {
  const bool moves = rec_.hold == HoldReason::none;
  rec_.mode = moves ? "SERVO" : "HOLD";
  if (moves) {
    ++tally_.servo;
    tally_.commanded += rec_.dp;
  } else {
    ++tally_.holds[rec_.hold];
  }
  tally_.estimate_ms.push_back(rec_.estimate_s * 1e3);
  tally_.latency_ms.push_back(rec_.latency_s * 1e3);
  if (cycle_.samples() > 0) tally_.cycle_ms.push_back(rec_.cycle_s * 1e3);
}

vvs::v1::Envelope FrameStep::command(std::uint64_t sequence) const {
  const bool moves = rec_.hold == HoldReason::none;
  return make_command(sequence, moves ? vvs::v1::COMMAND_MODE_SERVO : vvs::v1::COMMAND_MODE_HOLD,
                      rec_.capture_time_ns, rec_.cycle_s, rec_.dp, rec_.dw,
                      est_[0].tracked && est_[1].tracked, est_[0].iterations + est_[1].iterations);
}

}  // namespace vvs::server
