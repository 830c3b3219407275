#include "host/server/vision_pipeline.hpp"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <numbers>
#include <thread>

#include <spdlog/spdlog.h>

#include "common/clock.hpp"
#include "common/process.hpp"
#include "common/units.hpp"
#include "host/capture/video_capture_source.hpp"
#include "host/pbvs/taught_pose.hpp"
#include "host/server/controller_link.hpp"
#include "host/server/frame_log.hpp"
#include "host/server/frame_mailbox.hpp"
#include "host/server/frame_step.hpp"
#include "host/server/overlay.hpp"
#include "host/server/servo_gate.hpp"
#include "host/server/vision_setup.hpp"
#include "proto/eigen_convert.hpp"

namespace vvs::server {

using host::CameraConfig;
using host::OverlayConfig;
using host::PartConfig;
using host::VisionConfig;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Nearest-rank percentile (0 for none).
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5)];
}

// Reads stereo pairs from the source into the mailbox until stopped, the
// source ends or fails. A live camera (or a recorded one paced like it) drops
// what the estimator has no time for; a free-running recording is estimated
// frame by frame.
class CaptureThread {
 public:
  CaptureThread(const host::VisionConfig& v, capture::CameraSource& source)
      : source_(source),
        mailbox_(!v.cameras.realtime && v.cameras.kind != CameraConfig::Kind::shared_memory &&
                 !(v.cameras.kind == CameraConfig::Kind::video &&
                   capture::is_live_device(v.cameras.left))),
        thread_([this] { run(); }) {}
  ~CaptureThread() { stop(); }
  FrameMailbox& mailbox() { return mailbox_; }
  // Why the source failed (after take() reported failed).
  std::string error() const { return error_.empty() ? source_.error() : error_; }
  void stop() {
    if (!thread_.joinable()) return;
    stop_ = true;
    mailbox_.stop();
    thread_.join();
  }

 private:
  void run() {
    try {
      capture::StereoFrame frame;
      while (!stop_) {
        const auto st = source_.read(frame, 100);
        if (st == capture::ReadStatus::frame) {
          if (!mailbox_.put(frame)) return;
        } else if (st != capture::ReadStatus::timeout) {
          mailbox_.close(st);
          return;
        }
      }
    } catch (const std::exception& e) {  // no exception may end a thread (std::terminate)
      error_ = e.what();
      mailbox_.close(capture::ReadStatus::failed);
    }
  }
  capture::CameraSource& source_;
  FrameMailbox mailbox_;
  std::atomic<bool> stop_{false};
  std::string error_;  // written before mailbox_.close(), read after take() sees it
  std::thread thread_;
};

// How the frame loop ended.
struct LoopEnd {
  bool faulted = false;
  std::string failure;  // empty: none
};

// One command per frame until the source ends, a stop condition or a fault.
LoopEnd frame_loop(const host::VisionConfig& v, const RunOptions& options, FrameStep& step,
                   CaptureThread& capture, ControllerLink& ctl, FrameLog& log,
                   std::optional<Overlay>& overlay, std::uint64_t& sequence,
                   std::vector<std::uint64_t>& frame_commands) {
  capture::StereoFrame frame;
  try {
    while (!stop_requested()) {
      if (ctl.status().faulted) return {true, {}};  // no motion command after a fault
      const auto st = capture.mailbox().take(frame, v.cameras.timeout_s);
      if (st == capture::ReadStatus::timeout) {
        step.camera_gap();
        spdlog::warn("no stereo pair for {:.0f} ms: holding", v.cameras.timeout_s * 1e3);
        ctl.send(still_command(++sequence, vvs::v1::COMMAND_MODE_HOLD, step.image_cycle_s()));
        continue;
      }
      if (st == capture::ReadStatus::end) return {};
      if (st == capture::ReadStatus::failed)
        return {false, "camera source failed: " + capture.error()};
      const FrameRecord& rec = step.step(frame, reported_hand(ctl));
      // A fault reported while this frame was estimated: no motion command.
      if (ctl.status().faulted) return {true, {}};
      frame_commands.push_back(++sequence);
      ctl.send(step.command(sequence));
      log.write(rec);
      if (overlay) {
        const bool moves = rec.hold == HoldReason::none;
        char caption[160];
        std::snprintf(caption, sizeof caption,
                      "frame %llu  %s%s%s  |e| %.2f mm %.2f deg  T %.1f ms",
                      static_cast<unsigned long long>(rec.frame), rec.mode, moves ? "" : ": ",
                      moves ? "" : to_string(rec.hold), rec.error.head<3>().norm() * 1e3,
                      rec.error.tail<3>().norm() * vvs::kDegPerRad, rec.cycle_s * 1e3);
        overlay->draw(rec.frame, step.left(), step.right(), step.estimates(), caption);
      }
      if (options.max_frames > 0 && rec.frame >= static_cast<std::uint64_t>(options.max_frames))
        return {};
      if (step.settled()) return {};
    }
  } catch (const std::exception& e) {
    // Estimation, overlay or log trouble: end like any failure, in a held arm.
    return {false, e.what()};
  }
  return {};
}

// The one summary line the tests and cell-experiments read.
void print_summary(const StepTally& t, const ControllerLink& ctl, const ControllerStatus& cs,
                   const capture::SourceCounters& counters, std::uint64_t overwritten,
                   bool acknowledged, const std::vector<std::uint64_t>& frame_commands) {
  const Eigen::Vector3d hand = (proto::to_eigen(cs.latest.hand().position_m()) -
                                proto::to_eigen(cs.first.hand().position_m())) *
                               1e3;
  // Capture to the tick that applied it, for the commands made from frames.
  std::vector<double> motion_ms;
  for (const auto& a : ctl.applied())
    if (std::binary_search(frame_commands.begin(), frame_commands.end(), a.sequence))
      motion_ms.push_back(static_cast<double>(a.latency_ns) * 1e-6);
  std::string hold_text;
  for (const auto& [reason, n] : t.holds)
    hold_text +=
        std::string(hold_text.empty() ? "" : ",") + to_string(reason) + ":" + std::to_string(n);
  std::replace(hold_text.begin(), hold_text.end(), ' ', '_');
  const auto& e = t.last_error;
  const auto n = [](std::uint64_t x) { return static_cast<unsigned long long>(x); };
  std::printf(
      "vision-server: summary frames=%llu servo=%llu hold=%llu holds=[%s] settled_run=%d "
      "camera_timeouts=%llu dropped_stale=%llu dropped_skew=%llu missed=%llu sent=%llu "
      "acknowledged=%s controller_accepted=%llu controller_refused=%llu controller_state=%s "
      "controller_fault=\"%s\" hand_moved_mm=[%.3f, %.3f, %.3f] commanded_mm=[%.3f, %.3f, %.3f] "
      "last_error_mm=[%.4f, %.4f, %.4f] last_error_deg=[%.4f, %.4f, %.4f] estimate_ms=%.2f "
      "T_ms=%.2f latency_ms=%.2f capture_to_motion_ms=%.2f capture_to_motion_p99_ms=%.2f "
      "capture_to_motion_samples=%zu %s\n",
      n(t.frames), n(t.servo), n(t.frames - t.servo + t.camera_timeouts), hold_text.c_str(),
      t.settled_run, n(t.camera_timeouts), n(overwritten + counters.dropped_stale),
      n(counters.dropped_skew), n(counters.missed), n(ctl.sent()), acknowledged ? "yes" : "no",
      n(cs.latest.commands_accepted()), n(cs.latest.commands_refused()),
      vvs::v1::SupervisorState_Name(cs.latest.state()).c_str(), cs.fault.c_str(), hand.x(),
      hand.y(), hand.z(), t.commanded.x() * 1e3, t.commanded.y() * 1e3, t.commanded.z() * 1e3,
      e[0] * 1e3, e[1] * 1e3, e[2] * 1e3, e[3] * vvs::kDegPerRad, e[4] * vvs::kDegPerRad,
      e[5] * vvs::kDegPerRad, median(t.estimate_ms), median(t.cycle_ms), median(t.latency_ms),
      median(motion_ms), percentile(motion_ms, 0.99), motion_ms.size(),
      ctl.reject_summary().c_str());
  std::fflush(stdout);
}

}  // namespace

int run_pipeline(const host::HostConfig& config, const proto::Link& link,
                 const RunOptions& options) {
  const host::VisionConfig& v = *config.vision;
  VisionSetup setup = set_up(v, true);
  pbvs::TaughtPose taught = pbvs::load_taught_pose(v.pbvs.taught_pose);
  if (taught.object_m != setup.parts[0].name || taught.object_f != setup.parts[1].name)
    throw std::runtime_error(v.pbvs.taught_pose.string() + ": taught for " + taught.object_m +
                             " relative to " + taught.object_f + ", but the parts are " +
                             setup.parts[0].name + " and " + setup.parts[1].name);
  FrameLog log(v.frames_csv);
  std::optional<Overlay> overlay;
  if (v.overlay.mode != OverlayConfig::Mode::off)
    overlay.emplace(v.overlay, *setup.gl, setup.rig,
                    std::vector<parts::Mesh>{setup.parts[0].mesh, setup.parts[1].mesh});
  ControllerLink ctl(link, v.controller_csv);
  std::printf("vision-server: %s, %s estimating %s (M) and %s (F), controller at %s%s%s\n",
              setup.source->describe().c_str(), std::string(setup.estimator->name()).c_str(),
              setup.parts[0].name.c_str(), setup.parts[1].name.c_str(),
              link.peer.to_string().c_str(), overlay ? ", overlay to " : "",
              overlay ? overlay->describe().c_str() : "");
  std::fflush(stdout);

  // Enable. A fault the controller still reports from before is why it needs
  // the ENABLE; one after it is this run's.
  std::uint64_t sequence = 1;
  // T before the first measured cycle: the source's nominal rate.
  const double nominal_cycle_s =
      1.0 / (setup.sequence ? setup.sequence->info().fps : std::max(1.0, v.cameras.fps));
  if (const std::string why =
          ctl.enable(still_command(sequence, vvs::v1::COMMAND_MODE_ENABLE, nominal_cycle_s),
                     options.ack_timeout_s);
      !why.empty()) {
    std::fprintf(stderr, "vision-server: %s\n", why.c_str());
    return 1;
  }
  ctl.clear_fault();
  ctl.clear_applied();  // what a previous session's commands reported is not this run's
  for (int i = 0; i < 2; ++i)
    setup.estimator->start(i, initial_pose(v, setup, i, reported_hand(ctl)));

  MonotonicClock clock;
  FrameStep step(v, setup, std::move(taught), clock, nominal_cycle_s, options.until_settled);
  std::vector<std::uint64_t> frame_commands;  // sequences of the commands made from frames
  CaptureThread capture(v, *setup.source);
  LoopEnd end = frame_loop(v, options, step, capture, ctl, log, overlay, sequence, frame_commands);
  capture.stop();
  if (ctl.status().faulted) end.faulted = true;

  // End at rest: a final HOLD the controller acknowledges (none after a fault).
  bool acknowledged = false;
  if (!end.faulted) {
    const std::uint64_t last = ++sequence;
    ctl.send(still_command(last, vvs::v1::COMMAND_MODE_HOLD, step.image_cycle_s()));
    acknowledged = ctl.wait(
        [last](const ControllerStatus& s) {
          return s.faulted || (s.latest.last_command_sequence() == last &&
                               s.latest.state() == vvs::v1::SUPERVISOR_STATE_HOLDING);
        },
        options.ack_timeout_s);
    if (ctl.status().faulted) end.faulted = true, acknowledged = false;
  }
  ctl.stop();
  const ControllerStatus cs = ctl.status();
  print_summary(step.tally(), ctl, cs, setup.source->counters(), capture.mailbox().overwritten(),
                acknowledged, frame_commands);
  if (end.faulted) {
    std::fprintf(stderr, "vision-server: motion stopped: the controller reported a fault: %s\n",
                 cs.fault.c_str());
    return 3;
  }
  if (!end.failure.empty()) {
    std::fprintf(stderr, "vision-server: %s\n", end.failure.c_str());
    return 1;
  }
  if (!acknowledged) {
    std::fprintf(stderr, "vision-server: the controller did not acknowledge the final hold\n");
    return 1;
  }
  return 0;
}

}  // namespace vvs::server
