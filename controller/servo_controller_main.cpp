// servo-controller: receives authenticated servo commands from the vision
// server, checks them against the limits, applies them, and reports telemetry.
// Until the drive backends and the 1 ms loop exist, only --dry-run is available:
// commands move a virtual hand (controller/dry_run_hand.hpp).
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/clock.hpp"
#include "common/config_reader.hpp"
#include "common/process.hpp"
#include "controller/command_check.hpp"
#include "controller/controller_config.hpp"
#include "controller/dry_run_hand.hpp"
#include "proto/link_config.hpp"
#include "proto/link_summary.hpp"

namespace {

using vvs::controller::ControllerConfig;

struct Stats {
  std::uint64_t accepted = 0;
  std::uint64_t refused = 0;
  std::uint64_t last_sequence = 0;
  std::int64_t last_applied_ns = 0;
  vvs::v1::SupervisorState state = vvs::v1::SUPERVISOR_STATE_HOLDING;
};

void fill_telemetry(const Stats& s, const vvs::controller::DryRunHand& hand,
                    const vvs::proto::SecureReceiver& rx, std::uint64_t seq,
                    vvs::v1::Telemetry& t) {
  t.set_sequence(seq);
  t.set_time_ns(vvs::wall_time_ns());
  t.set_state(s.state);
  vvs::proto::to_proto(hand.base_T_hand(), *t.mutable_hand());
  t.set_last_command_sequence(s.last_sequence);
  t.set_last_command_applied_time_ns(s.last_applied_ns);
  rx.fill(*t.mutable_rejected());
  t.set_commands_accepted(s.accepted);
  t.set_commands_refused(s.refused);
  t.set_realtime(false);  // dry run: no SCHED_FIFO loop yet
}

int run_dry(const ControllerConfig& cfg, const vvs::proto::Link& link, double duration_s) {
  auto endpoint = link.open(vvs::proto::PeerRole::controller, vvs::proto::PeerRole::host);
  spdlog::info("dry run: listening on {}, telemetry to {} at {} Hz",
               endpoint->local_address().to_string(), link.peer.to_string(), cfg.telemetry_rate_hz);
  // Tests and scripts read the bound port here (bind_port 0 lets the kernel pick).
  std::printf("servo-controller: listening on %s\n", endpoint->local_address().to_string().c_str());
  std::fflush(stdout);

  const std::int64_t started_wall_ns = vvs::wall_time_ns();
  Stats stats;
  vvs::controller::DryRunHand hand;
  vvs::v1::Envelope out;
  std::uint64_t telemetry_seq = 0;
  const auto period_ns = static_cast<std::int64_t>(1e9 / cfg.telemetry_rate_hz);
  const auto start_ns = vvs::monotonic_ns();
  const auto end_ns = duration_s > 0 ? start_ns + static_cast<std::int64_t>(duration_s * 1e9) : 0;
  auto next_telemetry_ns = start_ns;
  vvs::proto::SecureEndpoint::Received in;

  while (!vvs::stop_requested() && (end_ns == 0 || vvs::monotonic_ns() < end_ns)) {
    const auto wait_ms =
        std::max<std::int64_t>(0, (next_telemetry_ns - vvs::monotonic_ns()) / 1'000'000);
    if (endpoint->receive(static_cast<int>(wait_ms), in) && in.envelope.has_command()) {
      const auto& c = in.envelope.command();
      const auto check =
          vvs::controller::check_command(c, cfg.limits, vvs::wall_time_ns(), started_wall_ns);
      if (!check.ok()) {
        ++stats.refused;
        spdlog::warn("refused command {}: {}", c.sequence(), check.reason);
        auto& f = *out.mutable_telemetry()->add_faults();
        f.set_code(check.code);
        f.set_reason(check.reason);
        f.set_time_ns(vvs::wall_time_ns());
        f.set_command_sequence(c.sequence());
        // Faults go out at once, with the next telemetry, so the host sees them.
        next_telemetry_ns = vvs::monotonic_ns();
      } else {
        hand.apply(c);
        ++stats.accepted;
        stats.last_sequence = c.sequence();
        stats.last_applied_ns = vvs::wall_time_ns();
        stats.state = c.mode() == vvs::v1::COMMAND_MODE_SERVO  ? vvs::v1::SUPERVISOR_STATE_SERVOING
                      : c.mode() == vvs::v1::COMMAND_MODE_HOLD ? vvs::v1::SUPERVISOR_STATE_HOLDING
                                                               : vvs::v1::SUPERVISOR_STATE_DISABLED;
        spdlog::debug("applied command {} ({})", c.sequence(), vvs::v1::CommandMode_Name(c.mode()));
      }
    }
    if (vvs::monotonic_ns() >= next_telemetry_ns) {
      fill_telemetry(stats, hand, endpoint->receiver(), ++telemetry_seq, *out.mutable_telemetry());
      endpoint->send(out, link.peer);
      out.Clear();
      next_telemetry_ns += period_ns;
      if (next_telemetry_ns < vvs::monotonic_ns())
        next_telemetry_ns = vvs::monotonic_ns() + period_ns;
    }
  }

  const Eigen::Vector3d p = hand.base_T_hand().translation() * 1e3;
  std::printf(
      "servo-controller: summary accepted=%llu refused=%llu last_sequence=%llu %s "
      "hand_mm=[%.3f, %.3f, %.3f]\n",
      static_cast<unsigned long long>(stats.accepted),
      static_cast<unsigned long long>(stats.refused),
      static_cast<unsigned long long>(stats.last_sequence),
      vvs::proto::reject_summary(endpoint->receiver()).c_str(), p.x(), p.y(), p.z());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"servo-controller: the real-time side of the stereo visual-servoing cell."};
  std::filesystem::path config_file;
  bool check_only = false;
  bool dry_run = false;
  double duration_s = 0.0;
  app.add_option("--config", config_file, "YAML configuration file")->required();
  app.add_flag("--check-config", check_only, "validate the configuration and key file, then exit");
  app.add_flag("--dry-run", dry_run, "no drives: apply commands to a simulated hand");
  app.add_option("--duration", duration_s, "stop after this many seconds (0: until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e9));
  CLI11_PARSE(app, argc, argv);

  ControllerConfig cfg;
  std::optional<vvs::proto::Link> link;
  try {
    cfg = vvs::controller::load_controller_config(config_file);
    link = vvs::proto::Link::prepare(cfg.link);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "servo-controller: %s\n", e.what());
    return 2;
  }
  if (check_only) {
    std::printf("servo-controller: %s is valid (key id %08x, listen %s, telemetry to %s)\n",
                config_file.c_str(), link->key.id(), link->bind.to_string().c_str(),
                link->peer.to_string().c_str());
    return 0;
  }
  if (!dry_run) {
    std::fprintf(stderr,
                 "servo-controller: no drive backend is configured in this build; run with "
                 "--dry-run\n");
    return 2;
  }
  vvs::set_log_level(cfg.log_level);
  vvs::install_stop_signals();
  try {
    return run_dry(cfg, *link, duration_s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "servo-controller: %s\n", e.what());
    return 1;
  }
}
