// sim-drives: the seven CiA 402 drives of a servo-controller configuration,
// simulated, each its own node (own connection) on the configured buses, in
// real time. Until cell-sim hosts them, this is the drives' stand-in for the
// hardware-in-the-loop tests against fakecan-hub.
//   sim-drives --config servo-controller.yaml [--start-deg 0,30,0,-75,0,45,0]
//              [--fault JOINT:CODE:AFTER_MS] [--silence JOINT:AFTER_MS]
//              [--faults-on-sigusr1]
// Prints "sim-drives: ready" when every drive is powered, and on SIGINT /
// SIGTERM a summary: final joints, the largest following error, per-drive state.
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/config_reader.hpp"
#include "common/process.hpp"
#include "controller/drives_config.hpp"
#include "controller/kinematics/robot_model.hpp"
#include "controller/rt/clock.hpp"
#include "controller/rt/rt_loop.hpp"
#include "hw/can/open_bus.hpp"
#include "hw/canopen/sim_cia402_drive.hpp"

namespace {

constexpr double kDeg = std::numbers::pi / 180;
std::atomic<bool> armed_by_signal{false};
void on_usr1(int) {
  armed_by_signal = true;
}

struct Timed {
  int joint = 0;
  std::uint16_t code = 0;
  double after_s = 0;
  bool done = false;
};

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
    std::vector<Timed> timed;
    for (const auto& f : faults) {
      unsigned j = 0, code = 0;
      double ms = 0;
      if (std::sscanf(f.c_str(), "%u:%x:%lf", &j, &code, &ms) != 3 || j < 1 || j > 7)
        throw std::invalid_argument("--fault " + f + ": expected JOINT:CODE:AFTER_MS");
      timed.push_back({static_cast<int>(j) - 1, static_cast<std::uint16_t>(code), ms / 1e3});
    }
    for (const auto& f : silences) {
      unsigned j = 0;
      double ms = 0;
      if (std::sscanf(f.c_str(), "%u:%lf", &j, &ms) != 2 || j < 1 || j > 7)
        throw std::invalid_argument("--silence " + f + ": expected JOINT:AFTER_MS");
      timed.push_back({static_cast<int>(j) - 1, 0, ms / 1e3});
    }

    std::vector<std::unique_ptr<vvs::can::CanBus>> links;
    std::vector<std::unique_ptr<vvs::canopen::SimCia402Drive>> drives;
    std::vector<int> joint_of;
    for (const auto& bus : cfg.canopen.buses) {
      for (std::size_t k = 0; k < bus.joints.size(); ++k) {
        const auto j = static_cast<std::size_t>(bus.joints[k]);
        const auto& sc = cfg.scaling[j];
        const double cpr = std::abs(sc.counts_per_rad());
        vvs::canopen::SimDriveParams p;
        p.node = bus.node_ids[k];
        p.axis.max_velocity = robot.limits[j].max_velocity_rad_s * cpr;
        p.axis.max_acceleration = accel_deg_s2 * kDeg * cpr;
        p.axis.lag_s = lag_ms / 1e3;
        p.start_counts = sc.to_counts(start_deg[j] * kDeg);
        links.push_back(vvs::can::make_can_bus(bus.uri));
        links.back()->open();
        drives.push_back(std::make_unique<vvs::canopen::SimCia402Drive>(*links.back(), p));
        joint_of.push_back(bus.joints[k]);
      }
    }
    vvs::install_stop_signals();
    // Simulated hardware keeps its own time: a starved simulator would look like
    // lost PDOs to the master. Not granted (no privilege): it runs anyway.
    const auto rt = vvs::rt::make_realtime({rt_priority, -1, true});
    if (!rt.problems.empty())
      std::fprintf(stderr, "sim-drives: not real-time: %s\n", rt.problems.c_str());
    vvs::rt::MonotonicClock clock;
    const std::int64_t t0 = clock.now_ns();
    for (auto& d : drives) d->power_on(t0);
    std::signal(SIGUSR1, on_usr1);
    std::int64_t armed_at = on_signal ? -1 : t0;
    std::printf("sim-drives: ready, %zu drives on %zu buses\n", drives.size(),
                cfg.canopen.buses.size());
    std::fflush(stdout);
    std::int64_t t = t0;
    while (!vvs::stop_requested()) {
      t += 250'000;
      clock.sleep_until(t);
      const std::int64_t now = clock.now_ns();
      if (armed_at < 0 && armed_by_signal) armed_at = now;
      for (auto& e : timed) {
        if (e.done || armed_at < 0 || static_cast<double>(now - armed_at) * 1e-9 < e.after_s)
          continue;
        e.done = true;
        for (std::size_t i = 0; i < drives.size(); ++i) {
          if (joint_of[i] != e.joint) continue;
          if (e.code != 0)
            drives[i]->inject_fault(e.code);
          else
            drives[i]->set_silent(true);
        }
      }
      for (auto& d : drives) d->step(now);
      if (now - t > 50'000'000) t = now;  // far behind (a stopped process): no catch-up burst
    }
    std::string q = "[", states;
    double worst = 0;
    int power_offs = 0;
    for (int j = 0; j < vvs::kin::kJoints; ++j) {
      for (std::size_t i = 0; i < drives.size(); ++i) {
        if (joint_of[i] != j) continue;
        const auto& sc = cfg.scaling[static_cast<std::size_t>(j)];
        const auto& a = drives[i]->axis();
        char b[32];
        std::snprintf(b, sizeof b, "%s%.4f", j ? ", " : "",
                      (sc.offset_rad + a.position_exact() / sc.counts_per_rad()) / kDeg);
        q += b;
        worst = std::max(worst, a.max_following_error() / std::abs(sc.counts_per_rad()) / kDeg);
        power_offs += a.power_offs_while_moving();
        states += std::string(j ? "," : "") + vvs::drives::cia402::state_name(a.state());
        states.erase(std::remove(states.begin(), states.end(), ' '), states.end());
      }
    }
    std::printf(
        "sim-drives: summary final_joints_deg=%s] max_following_error_deg=%.4f "
        "power_offs_while_moving=%d states=%s\n",
        q.c_str(), worst, power_offs, states.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sim-drives: %s\n", e.what());
    return 2;
  }
}
