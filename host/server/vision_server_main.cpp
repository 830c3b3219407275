// vision-server: estimates the parts' poses from the stereo cameras and streams
// servo commands to the controller.
//   vision-server --config C [run]   the camera pipeline (host/server/vision_pipeline.hpp)
//   vision-server --config C teach   store the parts' relative pose as the goal
//   vision-server --config C --test-stream   a scripted command stream over the
//     real, authenticated link, acknowledged through the controller's telemetry
//     (a link check for bring-up, no cameras).
#include <cstdio>
#include <random>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/clock.hpp"
#include "common/config_reader.hpp"
#include "common/process.hpp"
#include "host/camera/stereo_calibration.hpp"
#include "host/parts/part_model.hpp"
#include "host/server/controller_link.hpp"
#include "host/server/cycle_average.hpp"
#include "host/server/host_config.hpp"
#include "host/server/teach.hpp"
#include "host/server/vision_pipeline.hpp"
#include "proto/eigen_convert.hpp"
#include "proto/link_config.hpp"
#include "proto/link_summary.hpp"

namespace {

using vvs::host::HostConfig;
using vvs::host::TestStreamConfig;

struct ControllerView {
  bool seen = false;
  bool faulted = false;
  vvs::v1::Telemetry first;  // the hand where this stream found it
  vvs::v1::Telemetry latest;
  std::string newest_fault;  // the newest fault text since the ENABLE (new_fault_text)
};

// Receives telemetry until `until_ns` (monotonic); true if the stream must stop.
bool drain_telemetry(vvs::proto::SecureEndpoint& endpoint, std::int64_t until_ns,
                     ControllerView& view) {
  vvs::proto::SecureEndpoint::Received in;
  for (;;) {
    const auto left_ms = (until_ns - vvs::monotonic_ns()) / 1'000'000;
    if (!endpoint.receive(static_cast<int>(std::max<std::int64_t>(0, left_ms)), in)) break;
    if (!in.envelope.has_telemetry()) continue;
    const auto& t = in.envelope.telemetry();
    if (view.seen && t.sequence() <= view.latest.sequence()) continue;  // reordered
    for (const auto& f : t.faults()) {
      spdlog::error("controller fault on command {}: {} ({})", f.command_sequence(), f.reason(),
                    vvs::v1::FaultCode_Name(f.code()));
      view.faulted = true;
    }
    if (t.state() == vvs::v1::SUPERVISOR_STATE_FAULT) view.faulted = true;
    if (std::string text = vvs::server::new_fault_text(t, view.seen ? &view.latest : nullptr);
        !text.empty())
      view.newest_fault = std::move(text);
    if (!view.seen) view.first = t;
    view.latest = t;
    view.seen = true;
    if (vvs::monotonic_ns() >= until_ns) break;
  }
  return view.faulted || vvs::stop_requested();
}

// After the ENABLE: waits until the controller reports itself enabled. A fault
// it still reports from before (the reason it needed an ENABLE) is not this
// stream's; one after the enable is.
bool wait_enabled(vvs::proto::SecureEndpoint& endpoint, double timeout_s, ControllerView& view) {
  const auto deadline = vvs::monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  while (!vvs::stop_requested() && vvs::monotonic_ns() < deadline) {
    drain_telemetry(endpoint, std::min(deadline, vvs::monotonic_ns() + 20'000'000), view);
    const auto st = view.latest.state();
    if (view.seen && view.latest.last_command_sequence() == 1 &&
        (st == vvs::v1::SUPERVISOR_STATE_HOLDING || st == vvs::v1::SUPERVISOR_STATE_SERVOING ||
         st == vvs::v1::SUPERVISOR_STATE_ENABLING)) {
      view.faulted = false;  // what this batch said before the enable is old news
      return true;
    }
    view.faulted = false;
  }
  if (view.newest_fault.empty()) {
    spdlog::error("the controller did not report itself enabled within {:.0f} ms", timeout_s * 1e3);
  } else {
    spdlog::error("the controller did not enable: {}", view.newest_fault);
  }
  view.faulted = true;
  return false;
}

// Sequence 1 enables the controller, the last one holds, the rest servo.
void make_command(const TestStreamConfig& s, std::uint64_t seq, bool last, double cycle_s,
                  vvs::v1::Envelope& env) {
  auto& c = *env.mutable_command();
  const auto now = vvs::wall_time_ns();
  c.set_sequence(seq);
  c.set_send_time_ns(now);
  c.set_capture_time_ns(now);
  c.set_image_cycle_s(cycle_s);
  c.mutable_quality()->set_tracking(true);
  const bool enable = seq == 1;
  c.set_mode(enable ? vvs::v1::COMMAND_MODE_ENABLE
             : last ? vvs::v1::COMMAND_MODE_HOLD
                    : vvs::v1::COMMAND_MODE_SERVO);
  const double scale = last || enable ? 0.0 : 1.0;
  auto* dp = c.mutable_delta_position_m();
  dp->set_x(scale * s.step_m[0]);
  dp->set_y(scale * s.step_m[1]);
  dp->set_z(scale * s.step_m[2]);
  auto* dr = c.mutable_delta_rotation_rad();
  dr->set_x(scale * s.step_rad[0]);
  dr->set_y(scale * s.step_rad[1]);
  dr->set_z(scale * s.step_rad[2]);
}

int run_test_stream(const TestStreamConfig& s, const vvs::proto::Link& link) {
  auto endpoint = link.open(vvs::proto::PeerRole::host, vvs::proto::PeerRole::controller);
  const auto total = static_cast<std::uint64_t>(s.commands) + 2;  // + enable and the final hold
  std::printf("vision-server: sending %llu commands to %s every %.1f ms ±%.0f%%\n",
              static_cast<unsigned long long>(total), link.peer.to_string().c_str(),
              s.cycle_s * 1e3, s.jitter * 100);
  std::fflush(stdout);

  std::mt19937_64 rng(std::random_device{}());
  std::uniform_real_distribution<double> jitter(-s.jitter, s.jitter);
  vvs::server::CycleAverage cycle(10, s.cycle_s);
  ControllerView view;
  vvs::v1::Envelope env;
  std::uint64_t sent = 0;
  auto next_ns = vvs::monotonic_ns();
  for (std::uint64_t seq = 1; seq <= total; ++seq) {
    drain_telemetry(*endpoint, next_ns, view);
    if (seq == 1) {  // a fault from before is why we enable
      view.faulted = false;
      view.newest_fault.clear();
    }
    if (view.faulted || vvs::stop_requested()) break;
    cycle.tick(vvs::monotonic_ns());
    env.Clear();
    make_command(s, seq, seq == total, cycle.seconds(), env);
    if (endpoint->send(env, link.peer)) ++sent;
    next_ns += static_cast<std::int64_t>(s.cycle_s * (1.0 + jitter(rng)) * 1e9);
    // Starved (a loaded machine): skip ahead instead of a burst of near-zero cycles.
    next_ns = std::max(next_ns, vvs::monotonic_ns());
    if (seq == 1) {
      if (!wait_enabled(*endpoint, s.ack_timeout_s, view)) break;
      // The stream's clock starts once the controller is enabled (no burst to catch up).
      cycle = vvs::server::CycleAverage(10, s.cycle_s);
      next_ns = vvs::monotonic_ns() + static_cast<std::int64_t>(s.cycle_s * 1e9);
    }
  }

  // Acknowledged once telemetry reports the final hold applied and the arm at rest.
  auto done = [&] {
    return view.seen && view.latest.last_command_sequence() == total &&
           view.latest.state() == vvs::v1::SUPERVISOR_STATE_HOLDING;
  };
  const auto deadline = vvs::monotonic_ns() + static_cast<std::int64_t>(s.ack_timeout_s * 1e9);
  while (!view.faulted && !vvs::stop_requested() && !done() && vvs::monotonic_ns() < deadline) {
    drain_telemetry(*endpoint, std::min(deadline, vvs::monotonic_ns() + 50'000'000), view);
  }
  const bool acked = done() && !view.faulted;
  const auto& t = view.latest;
  const Eigen::Vector3d hand = (vvs::proto::to_eigen(t.hand().position_m()) -
                                vvs::proto::to_eigen(view.first.hand().position_m())) *
                               1e3;
  const auto& r = t.rejected();
  std::printf(
      "vision-server: summary sent=%llu acknowledged=%s controller_accepted=%llu "
      "controller_refused=%llu controller_last_sequence=%llu controller_rejected_bad_mac=%llu "
      "controller_rejected_replayed=%llu controller_state=%s hand_moved_mm=[%.3f, %.3f, %.3f] "
      "asked_mm=[%.3f, %.3f, %.3f] %s\n",
      static_cast<unsigned long long>(sent), acked ? "yes" : "no",
      static_cast<unsigned long long>(t.commands_accepted()),
      static_cast<unsigned long long>(t.commands_refused()),
      static_cast<unsigned long long>(t.last_command_sequence()),
      static_cast<unsigned long long>(r.bad_mac()), static_cast<unsigned long long>(r.replayed()),
      vvs::v1::SupervisorState_Name(t.state()).c_str(), hand.x(), hand.y(), hand.z(),
      s.commands * s.step_m[0] * 1e3, s.commands * s.step_m[1] * 1e3,
      s.commands * s.step_m[2] * 1e3, vvs::proto::reject_summary(endpoint->receiver()).c_str());
  return acked ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vision-server: stereo pose estimation and PBVS for the visual-servoing cell."};
  std::filesystem::path config_file;
  bool check_only = false;
  bool test_stream = false;
  app.add_option("--config", config_file, "YAML configuration file")->required();
  app.add_flag("--check-config", check_only, "validate the configuration and key file, then exit");
  app.add_flag("--test-stream", test_stream,
               "send the scripted command stream of test_stream: and wait for the controller's "
               "acknowledgement");
  vvs::server::RunOptions run;
  auto* run_cmd = app.add_subcommand("run", "the camera pipeline (the default)");
  run_cmd->add_option("--frames", run.max_frames, "stop after this many frames (0: all)")
      ->check(CLI::NonNegativeNumber);
  run_cmd
      ->add_option("--until-settled", run.until_settled,
                   "stop once the mean error of the last N servo frames is within "
                   "pbvs.settle_mm/settle_deg (0: never)")
      ->check(CLI::NonNegativeNumber);
  vvs::server::TeachOptions teach;
  auto* teach_cmd = app.add_subcommand("teach", "store ObjectM's pose relative to ObjectF");
  teach_cmd->add_option("--out", teach.out, "taught-pose file (default: pbvs.taught_pose)");
  teach_cmd->add_option("--left", teach.left_image, "left image (default: the camera source)");
  teach_cmd->add_option("--right", teach.right_image, "right image");
  teach_cmd->add_option("--passes", teach.passes, "estimator passes over the pair")
      ->check(CLI::Range(1, 1000));
  std::vector<double> goal;
  teach_cmd
      ->add_option("--goal", goal,
                   "store this goal instead of estimating one: ObjectM in ObjectF's frame, "
                   "x y z mm and roll pitch yaw deg")
      ->expected(6);
  CLI11_PARSE(app, argc, argv);
  if (goal.size() == 6) {
    teach.goal.emplace();
    std::copy(goal.begin(), goal.end(), teach.goal->begin());
  }

  HostConfig cfg;
  std::optional<vvs::proto::Link> link;
  try {
    cfg = vvs::host::load_host_config(config_file);
    link = vvs::proto::Link::prepare(cfg.link);
    if (cfg.vision) {  // the files the pipeline reads at start, checked now
      vvs::camera::load_stereo_calibration(cfg.vision->calibration);
      vvs::parts::load_part(cfg.vision->m.description);
      vvs::parts::load_part(cfg.vision->f.description);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vision-server: %s\n", e.what());
    return 2;
  }
  if (check_only) {
    std::printf("vision-server: %s is valid (key id %08x, listen %s, controller at %s%s)\n",
                config_file.c_str(), link->key.id(), link->bind.to_string().c_str(),
                link->peer.to_string().c_str(), cfg.vision ? ", camera pipeline" : "");
    return 0;
  }
  vvs::set_log_level(cfg.log_level);
  vvs::install_stop_signals();
  if (test_stream) {
    if (!cfg.test_stream) {
      std::fprintf(stderr, "vision-server: %s: --test-stream needs a test_stream: section\n",
                   config_file.c_str());
      return 2;
    }
    try {
      return run_test_stream(*cfg.test_stream, *link);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "vision-server: %s\n", e.what());
      return 1;
    }
  }
  if (!cfg.vision) {
    std::fprintf(stderr,
                 "vision-server: %s has no cameras: section (the camera pipeline); for a link "
                 "check use --test-stream\n",
                 config_file.c_str());
    return 2;
  }
  try {
    if (*teach_cmd) return vvs::server::teach(cfg, &*link, teach);
    return vvs::server::run_pipeline(cfg, *link, run);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vision-server: %s\n", e.what());
    return 1;
  }
}
