// sim-drives: the seven CiA 402 drives of a servo-controller configuration,
// simulated, each its own node (own connection) on the configured buses, in
// real time: the drives on their own, without the rest of the cell (cell-sim
// hosts the same drives with the arm and the cameras).
//   sim-drives --config servo-controller.yaml [--start-deg 0,30,0,-75,0,45,0]
//              [--fault JOINT:CODE:AFTER_MS] [--silence JOINT:AFTER_MS]
//              [--faults-on-sigusr1]
// Prints "sim-drives: ready" when every drive is powered, and on SIGINT /
// SIGTERM a summary: final joints, the largest following error, per-drive state.
// A thin wrapper: the drives, their scaling and the timed faults are a
// canopen::SimDriveRack (hw/sim/canopen/sim_drive_rack.hpp), which cell-sim hosts too.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/clock.hpp"
#include "common/config_reader.hpp"
#include "common/process.hpp"
#include "common/rt/rt_loop.hpp"
#include "common/units.hpp"
#include "controller/drives_config.hpp"
#include "controller/kinematics/robot_model.hpp"
#include "hw/sim/canopen/sim_drive_rack.hpp"

namespace {

std::atomic<bool> armed_by_signal{false};
void on_usr1(int) {
  armed_by_signal = true;
}

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) v.push_back(std::stod(item));
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sim-drives: simulated CiA 402 drives for a servo-controller configuration"};
  std::filesystem::path config_file;
  std::string start = "0,30,0,-75,0,45,0";
  std::vector<std::string> faults, silences;
  double accel_deg_s2 = 1000, lag_ms = 4;
  app.add_option("--config", config_file, "servo-controller YAML (robot and drives: sections)")
      ->required();
  app.add_option("--start-deg", start, "joint angles at power-on, deg, comma-separated");
  app.add_option("--fault", faults, "JOINT:CODE:AFTER_MS, e.g. 3:0x7305:500 (repeatable)");
  app.add_option("--silence", silences, "JOINT:AFTER_MS: the drive stops talking (repeatable)");
  app.add_option("--max-accel-deg-s2", accel_deg_s2, "drive acceleration limit");
  app.add_option("--lag-ms", lag_ms, "position-loop time constant");
  int rt_priority = 40;
  app.add_option("--rt-priority", rt_priority,
                 "SCHED_FIFO priority of the simulation loop (0: none); below the controller's");
  bool on_signal = false;
  app.add_flag("--faults-on-sigusr1", on_signal,
               "count the --fault / --silence delays from SIGUSR1 instead of from the start");
  CLI11_PARSE(app, argc, argv);

  try {
    auto doc = vvs::ConfigFile::load(config_file);
    auto root = doc.root();
    const auto robot = vvs::kin::load_robot(root.path("robot"));
    const double period_s = root.section("control").number("period_ms", 0.125, 10) * 1e-3;
    auto ds = root.section("drives");
    const auto cfg = vvs::controller::read_drives_config(ds, robot, period_s);
    const auto start_deg = parse_list(start);
    if (start_deg.size() != vvs::kin::kJoints)
      throw std::invalid_argument("--start-deg: expected 7 angles");
    vvs::canopen::SimRackParams params;
    for (int j = 0; j < vvs::kin::kJoints; ++j)
      params.start_rad[static_cast<std::size_t>(j)] =
          start_deg[static_cast<std::size_t>(j)] * vvs::kRadPerDeg;
    params.max_acceleration_rad_s2 = accel_deg_s2 * vvs::kRadPerDeg;
    params.lag_s = lag_ms / 1e3;
    // The command line whole before any bus is opened.
    struct Timed {
      int joint;
      std::uint16_t code;  // 0: silence
      double after_s;
    };
    std::vector<Timed> timed;
    for (const auto& f : faults) {
      unsigned j = 0, code = 0;
      double ms = 0;
      if (std::sscanf(f.c_str(), "%u:%x:%lf", &j, &code, &ms) != 3 || j < 1 || j > 7)
        throw std::invalid_argument("--fault " + f + ": expected JOINT:CODE:AFTER_MS");
      // As sim-drives always did: the code is taken modulo 2^16, and 0 silences the drive.
      timed.push_back({static_cast<int>(j) - 1, static_cast<std::uint16_t>(code), ms / 1e3});
    }
    for (const auto& f : silences) {
      unsigned j = 0;
      double ms = 0;
      if (std::sscanf(f.c_str(), "%u:%lf", &j, &ms) != 2 || j < 1 || j > 7)
        throw std::invalid_argument("--silence " + f + ": expected JOINT:AFTER_MS");
      timed.push_back({static_cast<int>(j) - 1, 0, ms / 1e3});
    }

    vvs::canopen::SimDriveRack rack(cfg.canopen, cfg.scaling, robot, params);
    for (const auto& e : timed) {
      if (e.code != 0)
        rack.add_timed_fault(e.joint, e.code, e.after_s);
      else
        rack.add_timed_silence(e.joint, e.after_s);
    }
    vvs::install_stop_signals();
    // Simulated hardware keeps its own time: a starved simulator would look like
    // lost PDOs to the master. Not granted (no privilege): it runs anyway.
    const auto rt = vvs::rt::make_realtime({rt_priority, -1, true});
    if (!rt.problems.empty())
      std::fprintf(stderr, "sim-drives: not real-time: %s\n", rt.problems.c_str());
    vvs::MonotonicClock clock;
    const std::int64_t t0 = clock.now_ns();
    rack.power_on(t0);
    std::signal(SIGUSR1, on_usr1);
    if (!on_signal) rack.arm_timed_faults(t0);
    std::printf("sim-drives: ready, %zu drives on %zu buses\n", rack.drive_count(),
                rack.bus_count());
    std::fflush(stdout);
    std::int64_t t = t0;
    while (!vvs::stop_requested()) {
      t += vvs::canopen::SimDriveRack::kStepPeriodNs;
      clock.sleep_until(t);
      const std::int64_t now = clock.now_ns();
      if (armed_by_signal) rack.arm_timed_faults(now);  // only the first arming counts
      rack.step(now);
      if (now - t > 50'000'000) t = now;  // far behind (a stopped process): no catch-up burst
    }
    const auto q = rack.joint_positions_rad();
    std::string joints;
    for (std::size_t j = 0; j < q.size(); ++j) {
      char b[32];
      std::snprintf(b, sizeof b, "%s%.4f", j ? ", " : "", q[j] / vvs::kRadPerDeg);
      joints += b;
    }
    std::printf(
        "sim-drives: summary final_joints_deg=[%s] max_following_error_deg=%.4f "
        "power_offs_while_moving=%d states=%s\n",
        joints.c_str(), rack.max_following_error_rad() / vvs::kRadPerDeg,
        rack.power_offs_while_moving(), rack.states().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim-drives: %s\n", e.what());
    return 2;
  }
}
