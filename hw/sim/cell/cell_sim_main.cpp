// cell-sim: the physical cell as one process, for the hardware-in-the-loop
// tests and the demo (docs/architecture.md "Processes"):
//   drives   the seven CiA 402 drives of the servo-controller configuration:
//            on their CAN buses (fakecan-hub), stepped every 250 µs on a
//            thread of their own (hw/sim/canopen/sim_drive_rack.hpp), or behind
//            a Modbus TCP gateway at the configuration's uri
//            (hw/sim/modbus/sim_modbus_gateway.hpp);
//   cameras  the arm's pose from the drives' actual positions, ObjectM in the
//            grasp, ObjectF at rest or moving, rendered for the stereo rig at
//            the configured frame rate into shared memory (cell_cameras.hpp);
//   truth    one CSV line per published frame (truth_log.hpp);
//   script   drive faults, silent drives, camera dropouts, occlusion,
//            ObjectF leaving the view, at given times (cell_script.hpp).
//   cell-sim --cell hw/models/cells/paper-cell.yaml --controller-config servo-controller.yaml
//            [--script faults.yaml] [--truth truth.csv] [--duration 30]
// Prints "cell-sim: ready" once the drives are powered and the first frame is
// out, and on SIGINT / SIGTERM (or after --duration) a summary line. With
// --script-on-sigusr1 the script's times count from SIGUSR1 (tests inject a
// fault at the moment they choose), else from the first frame.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <numbers>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>

#include "common/clock.hpp"
#include "common/config_reader.hpp"
#include "common/process.hpp"
#include "common/rt/rt_loop.hpp"
#include "common/units.hpp"
#include "controller/drives_config.hpp"
#include "controller/kinematics/robot_model.hpp"
#include "hw/modbus/modbus_config.hpp"
#include "hw/sim/canopen/sim_drive_rack.hpp"
#include "hw/sim/cell/cell_cameras.hpp"
#include "hw/sim/cell/cell_config.hpp"
#include "hw/sim/cell/cell_script.hpp"
#include "hw/sim/cell/truth_log.hpp"
#include "hw/sim/modbus/sim_modbus_gateway.hpp"

namespace {

using vvs::cell::CellEvent;

std::atomic<bool> g_armed{false};
extern "C" void on_usr1(int) {
  g_armed.store(true, std::memory_order_relaxed);
}

struct Options {
  std::filesystem::path cell_file, controller_file, script_file, truth_file;
  double duration_s = 0;
  int rt_priority = 40;
  std::string platform = "auto";
  bool on_signal = false;
};

// The script's clock: from the first frame, or (--script-on-sigusr1) from
// SIGUSR1. Read from the drive and the camera threads.
class ScriptClock {
 public:
  ScriptClock(std::int64_t t0, bool on_signal) : t0_(on_signal ? -1 : t0) {
    if (on_signal) std::signal(SIGUSR1, on_usr1);
  }
  // Seconds since the script started at monotonic time `now` (-1: not yet).
  double seconds(std::int64_t now) {
    std::int64_t s0 = t0_.load(std::memory_order_relaxed);
    if (s0 < 0 && g_armed.load(std::memory_order_relaxed)) {
      std::int64_t expected = -1;
      t0_.compare_exchange_strong(expected, now);
      s0 = t0_.load(std::memory_order_relaxed);
    }
    return s0 < 0 ? -1.0 : static_cast<double>(now - s0) * 1e-9;
  }

 private:
  std::atomic<std::int64_t> t0_;
};

// The drives: a CANopen rack (stepped on a thread of cell-sim's) or a Modbus
// gateway (served on its own thread). Either publishes a JointSnapshot.
struct CellDrives {
  std::unique_ptr<vvs::canopen::SimDriveRack> rack;
  std::unique_ptr<vvs::modbus::SimModbusGateway> gateway;
  std::unique_ptr<vvs::modbus::SimModbusServer> server;
  const vvs::drives::JointSnapshot* joints = nullptr;
};

CellDrives make_modbus_gateway(const Options& o, const vvs::controller::DrivesConfig& drives_cfg,
                               const vvs::kin::RobotModel& robot, const std::array<double, 7>& q0,
                               const vvs::cell::CellScript& script) {
  for (const auto& e : script.drive)
    if (e.kind == CellEvent::Kind::drive_silent)
      throw std::runtime_error(o.script_file.string() +
                               ": drive_silent: a Modbus gateway has no silent axis; use "
                               "drive_fault, or the CANopen backend");
  const auto& sc = drives_cfg.scaling;
  for (const auto& j : sc)
    if (j.counts_per_rev != sc[0].counts_per_rev || j.gear_ratio != sc[0].gear_ratio ||
        j.direction != 1 || j.offset_rad != 0)
      throw std::runtime_error(o.controller_file.string() +
                               ": drives.joints: the simulated gateway scales every axis "
                               "alike (direction +1, offset 0)");
  vvs::modbus::SimGatewayParams gp;
  gp.axes = 7;
  gp.address_offset = drives_cfg.modbus.address_offset;
  gp.word_order = drives_cfg.modbus.word_order;
  gp.scaling = sc[0];
  gp.start_rad.assign(q0.begin(), q0.end());
  gp.max_velocity_rad_s.clear();
  for (const auto& l : robot.limits) gp.max_velocity_rad_s.push_back(l.max_velocity_rad_s);
  const auto ep = vvs::modbus::parse_modbus_uri(drives_cfg.modbus.uri);
  if (ep.transport != vvs::modbus::Transport::tcp)
    throw std::runtime_error(o.controller_file.string() +
                             ": drives.modbus.uri: cell-sim serves Modbus TCP only");
  vvs::modbus::SimModbusLink link;
  link.address = ep.host;
  link.port = ep.port;
  const auto log = [](const std::string& line) {
    std::fprintf(stderr, "cell-sim: modbus: %s\n", line.c_str());
  };
  CellDrives d;
  d.gateway = std::make_unique<vvs::modbus::SimModbusGateway>(gp, log);
  d.server = std::make_unique<vvs::modbus::SimModbusServer>(*d.gateway, link, log);
  d.joints = &d.gateway->snapshot();
  return d;
}

CellDrives make_drives(const Options& o, const vvs::controller::DrivesConfig& drives_cfg,
                       const vvs::kin::RobotModel& robot, const std::array<double, 7>& q0,
                       const vvs::cell::CellScript& script) {
  if (drives_cfg.backend == vvs::controller::DriveBackend::modbus)
    return make_modbus_gateway(o, drives_cfg, robot, q0, script);
  vvs::canopen::SimRackParams rp;
  rp.start_rad = q0;
  CellDrives d;
  d.rack = std::make_unique<vvs::canopen::SimDriveRack>(drives_cfg.canopen, drives_cfg.scaling,
                                                        robot, rp);
  d.joints = &d.rack->snapshot();
  return d;
}

// Simulated hardware keeps its own time: a starved simulator would look like
// lost PDOs or a lost Modbus link to the master. Not granted (no privilege):
// it runs anyway.
void make_realtime(int priority, const char* what) {
  const auto rt = vvs::rt::make_realtime({priority, -1, false});
  if (!rt.problems.empty())
    std::fprintf(stderr, "cell-sim: %s not real-time: %s\n", what, rt.problems.c_str());
}

// The CANopen rack's loop, every SimDriveRack::kStepPeriodNs until `stop`,
// playing the script's drive events. The drives' power states are logged as
// they change (checked every 100 ms): a fault reaction of the drives
// themselves (a heartbeat consumer that lost its master) shows there, whoever
// else is gone.
void run_rack(vvs::canopen::SimDriveRack& rack, vvs::cell::CellScript& script, ScriptClock& clock_s,
              const std::atomic<bool>& stop, std::atomic<int>& drive_events) {
  vvs::MonotonicClock clock;
  std::int64_t t = clock.now_ns();
  rack.power_on(t);
  std::string logged_states;
  std::uint64_t steps = 0;
  while (!stop.load(std::memory_order_relaxed)) {
    t += vvs::canopen::SimDriveRack::kStepPeriodNs;
    clock.sleep_until(t);
    const std::int64_t now = clock.now_ns();
    const double script_s = clock_s.seconds(now);
    while (auto* e = script_s < 0 ? nullptr : vvs::cell::next_due(script.drive, script_s)) {
      if (e->kind == CellEvent::Kind::drive_fault)
        rack.inject_fault(e->joint, e->code);
      else
        rack.set_silent(e->joint, true);
      drive_events.fetch_add(1, std::memory_order_relaxed);
    }
    rack.step(now);
    if (++steps % 400 == 0) {
      std::string states = rack.states();
      if (states != logged_states) {
        std::fprintf(stderr, "cell-sim: drives %s\n", states.c_str());
        logged_states = std::move(states);
      }
    }
    if (now - t > 50'000'000) t = now;  // far behind (a stopped process): no burst
  }
}

// The camera side of the script at scene time `scene_s`: dropouts, occlusion
// and ObjectF's motion.
struct CameraScript {
  vvs::cell::CameraEffects effects;
  double occluded_until = -1, dark_until = -1;

  void play(std::vector<CellEvent>& events, double script_s, double scene_s) {
    while (auto* e = script_s < 0 ? nullptr : vvs::cell::next_due(events, script_s)) {
      if (e->kind == CellEvent::Kind::camera_dropout) {
        dark_until = scene_s + e->duration_s;
      } else if (e->kind == CellEvent::Kind::occlusion) {
        occluded_until = scene_s + e->duration_s;
      } else {
        effects.motion = e->motion;
        effects.motion_start_s = scene_s;
      }
    }
    effects.occluded = scene_s < occluded_until;
  }
  bool dark(double scene_s) const { return scene_s < dark_until; }
};

void print_ready(const CellDrives& d, const vvs::cell::CellCameras& cameras, double fps) {
  if (d.rack)
    std::printf("cell-sim: ready, %zu drives on %zu buses, frames to %s at %.0f frames/s\n",
                d.rack->drive_count(), d.rack->bus_count(), cameras.shm_name().c_str(), fps);
  else
    std::printf(
        "cell-sim: ready, 7 axes on a Modbus gateway at port %d, frames to %s at %.0f frames/s\n",
        d.server->port(), cameras.shm_name().c_str(), fps);
  std::fflush(stdout);
}

struct FrameCounts {
  std::uint64_t frames = 0, dark_frames = 0;
};

// The cameras at the cell's frame rate until a stop signal, the duration or a
// drive failure: each frame shows the arm at the drives' actual positions
// (a heartbeat only while the drives are unpowered or the camera is dark).
FrameCounts run_cameras(const Options& o, const vvs::cell::CellConfig& cell, CellDrives& drives,
                        vvs::cell::CellCameras& cameras, vvs::cell::TruthLog& truth,
                        vvs::cell::CellScript& script, ScriptClock& script_clock, std::int64_t t0,
                        const std::atomic<bool>& drive_failed, std::atomic<int>& drive_events) {
  CameraScript camera;
  FrameCounts n;
  const auto frame_ns = static_cast<std::int64_t>(1e9 / cell.fps);
  std::int64_t due = t0;
  bool ready = false;
  while (!vvs::stop_requested() && !drive_failed) {
    const double scene_s = static_cast<double>(due - t0) * 1e-9;
    if (o.duration_s > 0 && scene_s > o.duration_s) break;
    const double script_s = script_clock.seconds(due);
    if (drives.gateway && script_s >= 0) {  // the gateway takes fault requests from any thread
      while (auto* e = vvs::cell::next_due(script.drive, script_s)) {
        drives.gateway->request_fault(e->joint, e->code);
        drive_events.fetch_add(1, std::memory_order_relaxed);
      }
    }
    camera.play(script.camera, script_s, scene_s);
    while (vvs::monotonic_ns() < due && !vvs::stop_requested())
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    if (drives.joints->publishes() == 0) {
      cameras.heartbeat();  // the drives are not powered yet: no arm to show
    } else if (camera.dark(scene_s)) {
      cameras.heartbeat();  // the camera is dark, the writer alive
      ++n.dark_frames;
    } else {
      truth.write(cameras.shoot(drives.joints->read().position_rad, scene_s, camera.effects));
      ++n.frames;
      if (!ready) print_ready(drives, cameras, cell.fps);
      ready = true;
    }
    due += frame_ns;
    // Rendering slower than the frame rate: skip frames rather than burst.
    if (vvs::monotonic_ns() > due + frame_ns) due = vvs::monotonic_ns();
  }
  return n;
}

void print_summary(const CellDrives& d, const vvs::controller::DrivesConfig& drives_cfg,
                   const FrameCounts& n, int drive_events) {
  const auto q = d.rack ? d.rack->joint_positions_rad() : d.gateway->joint_positions_rad();
  std::string states = "modbus";
  double following = 0;
  int power_offs = 0;
  if (d.rack) {
    states = d.rack->states();
    following = d.rack->max_following_error_rad();
    power_offs = d.rack->power_offs_while_moving();
  } else {
    for (int a = 0; a < 7; ++a) {
      following = std::max(following, d.gateway->axis(a).max_following_error() /
                                          std::abs(drives_cfg.scaling[0].counts_per_rad()));
      power_offs += d.gateway->axis(a).power_offs_while_moving();
    }
  }
  std::printf(
      "cell-sim: summary frames=%llu dark_frames=%llu drive_events=%d "
      "final_joints_deg=[%.4f, %.4f, %.4f, %.4f, %.4f, %.4f, %.4f] "
      "max_following_error_deg=%.4f power_offs_while_moving=%d states=%s\n",
      static_cast<unsigned long long>(n.frames), static_cast<unsigned long long>(n.dark_frames),
      drive_events, q[0] / vvs::kRadPerDeg, q[1] / vvs::kRadPerDeg, q[2] / vvs::kRadPerDeg,
      q[3] / vvs::kRadPerDeg, q[4] / vvs::kRadPerDeg, q[5] / vvs::kRadPerDeg,
      q[6] / vvs::kRadPerDeg, following / vvs::kRadPerDeg, power_offs, states.c_str());
}

int run(const Options& o) {
  const auto cell = vvs::cell::load_cell_config(o.cell_file);
  const auto robot = vvs::kin::load_robot(cell.robot);
  auto doc = vvs::ConfigFile::load(o.controller_file);
  auto root = doc.root();
  const double period_s = root.section("control").number("period_ms", 0.125, 10) * 1e-3;
  auto ds = root.section("drives");
  const auto drives_cfg = vvs::controller::read_drives_config(ds, robot, period_s);
  vvs::cell::CellScript script;
  if (!o.script_file.empty()) script = vvs::cell::load_cell_script(o.script_file);
  std::array<double, 7> q0{};
  try {
    q0 = vvs::cell::start_joints(cell, robot);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(o.cell_file.string() + ": " + e.what());
  }
  CellDrives drives = make_drives(o, drives_cfg, robot, q0, script);

  vvs::render::GlContextOptions gl_options;
  gl_options.platform = vvs::render::parse_egl_platform(o.platform);
  vvs::render::GlContext gl(gl_options);
  vvs::cell::CellCameras cameras(cell, robot, gl);
  vvs::cell::TruthLog truth(o.truth_file);
  vvs::install_stop_signals();

  // The scene clock starts here; the script's clock here too, or at SIGUSR1.
  const std::int64_t t0 = vvs::monotonic_ns();
  ScriptClock script_clock(t0, o.on_signal);
  std::atomic<bool> stop{false};
  std::atomic<int> drive_events{0};
  if (drives.server) drives.server->start([&] { make_realtime(o.rt_priority, "Modbus gateway"); });
  std::string drive_error;  // set before drive_failed, read after
  std::atomic<bool> drive_failed{false};
  std::thread drive_thread([&] {
    if (!drives.rack) return;  // the Modbus server runs its own thread
    try {
      make_realtime(o.rt_priority, "drive loop");
      run_rack(*drives.rack, script, script_clock, stop, drive_events);
    } catch (const std::exception& e) {  // no exception may end a thread (std::terminate)
      drive_error = e.what();
      drive_failed = true;
    }
  });
  FrameCounts counts;
  std::string camera_error;
  try {
    counts = run_cameras(o, cell, drives, cameras, truth, script, script_clock, t0, drive_failed,
                         drive_events);
  } catch (const std::exception& e) {  // the threads are stopped before it is reported
    camera_error = e.what();
  }
  stop = true;
  drive_thread.join();
  if (drives.server) drives.server->stop();
  if (drive_failed) throw std::runtime_error("drive simulation: " + drive_error);
  if (!camera_error.empty()) throw std::runtime_error("cameras: " + camera_error);
  print_summary(drives, drives_cfg, counts, drive_events.load());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cell-sim: the simulated cell (drives, arm, parts, stereo cameras)"};
  Options o;
  app.add_option("--cell", o.cell_file, "cell layout (hw/models/cells/*.yaml)")->required();
  app.add_option("--controller-config", o.controller_file,
                 "servo-controller YAML: its drives: section says which drives are where")
      ->required();
  app.add_option("--script", o.script_file, "faults and events at given times (YAML)");
  app.add_option("--truth", o.truth_file, "ground-truth CSV, one line per frame");
  app.add_option("--duration", o.duration_s, "stop after this many seconds (0: on a signal)")
      ->check(CLI::NonNegativeNumber);
  app.add_option(
      "--rt-priority", o.rt_priority,
      "SCHED_FIFO priority of the drive loop or Modbus gateway (0: none); below the controller's");
  app.add_option("--platform", o.platform, "EGL platform: auto | device | surfaceless");
  app.add_flag("--script-on-sigusr1", o.on_signal,
               "count the script's times from SIGUSR1 instead of from the first frame");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cell-sim: %s\n", e.what());
    return 2;
  }
}
