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
//   cell-sim --cell hw/cells/paper-cell.yaml --controller-config servo-controller.yaml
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

constexpr double kDeg = std::numbers::pi / 180;
std::atomic<bool> g_armed{false};
extern "C" void on_usr1(int) {
  g_armed.store(true, std::memory_order_relaxed);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cell-sim: the simulated cell (drives, arm, parts, stereo cameras)"};
  std::filesystem::path cell_file, controller_file, script_file, truth_file;
  double duration_s = 0;
  int rt_priority = 40;
  std::string platform = "auto";
  bool on_signal = false;
  app.add_option("--cell", cell_file, "cell layout (hw/cells/*.yaml)")->required();
  app.add_option("--controller-config", controller_file,
                 "servo-controller YAML: its drives: section says which drives are where")
      ->required();
  app.add_option("--script", script_file, "faults and events at given times (YAML)");
  app.add_option("--truth", truth_file, "ground-truth CSV, one line per frame");
  app.add_option("--duration", duration_s, "stop after this many seconds (0: on a signal)")
      ->check(CLI::NonNegativeNumber);
  app.add_option(
      "--rt-priority", rt_priority,
      "SCHED_FIFO priority of the drive loop or Modbus gateway (0: none); below the controller's");
  app.add_option("--platform", platform, "EGL platform: auto | device | surfaceless");
  app.add_flag("--script-on-sigusr1", on_signal,
               "count the script's times from SIGUSR1 instead of from the first frame");
  CLI11_PARSE(app, argc, argv);

  try {
    const auto cell = vvs::cell::load_cell_config(cell_file);
    const auto robot = vvs::kin::load_robot(cell.robot);
    auto doc = vvs::ConfigFile::load(controller_file);
    auto root = doc.root();
    const double period_s = root.section("control").number("period_ms", 0.125, 10) * 1e-3;
    auto ds = root.section("drives");
    const auto drives_cfg = vvs::controller::read_drives_config(ds, robot, period_s);
    vvs::cell::CellScript script;
    if (!script_file.empty()) script = vvs::cell::load_cell_script(script_file);
    std::array<double, 7> q0{};
    try {
      q0 = vvs::cell::start_joints(cell, robot);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(cell_file.string() + ": " + e.what());
    }

    // The drives: a CANopen rack (stepped below on its own thread) or a Modbus
    // gateway (served on its own thread). Either publishes a JointSnapshot.
    const bool modbus = drives_cfg.backend == vvs::controller::DriveBackend::modbus;
    std::unique_ptr<vvs::canopen::SimDriveRack> rack;
    std::unique_ptr<vvs::modbus::SimModbusGateway> gateway;
    std::unique_ptr<vvs::modbus::SimModbusServer> server;
    const vvs::drives::JointSnapshot* joints = nullptr;
    if (modbus) {
      for (const auto& e : script.drive)
        if (e.kind == vvs::cell::CellEvent::Kind::drive_silent)
          throw std::runtime_error(script_file.string() +
                                   ": drive_silent: a Modbus gateway has no silent axis; use "
                                   "drive_fault, or the CANopen backend");
      const auto& sc = drives_cfg.scaling;
      for (const auto& j : sc)
        if (j.counts_per_rev != sc[0].counts_per_rev || j.gear_ratio != sc[0].gear_ratio ||
            j.direction != 1 || j.offset_rad != 0)
          throw std::runtime_error(controller_file.string() +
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
        throw std::runtime_error(controller_file.string() +
                                 ": drives.modbus.uri: cell-sim serves Modbus TCP only");
      vvs::modbus::SimModbusLink link;
      link.address = ep.host;
      link.port = ep.port;
      const auto log = [](const std::string& line) {
        std::fprintf(stderr, "cell-sim: modbus: %s\n", line.c_str());
      };
      gateway = std::make_unique<vvs::modbus::SimModbusGateway>(gp, log);
      server = std::make_unique<vvs::modbus::SimModbusServer>(*gateway, link, log);
      joints = &gateway->snapshot();
    } else {
      vvs::canopen::SimRackParams rp;
      rp.start_rad = q0;
      rack = std::make_unique<vvs::canopen::SimDriveRack>(drives_cfg.canopen, drives_cfg.scaling,
                                                          robot, rp);
      joints = &rack->snapshot();
    }

    vvs::render::GlContextOptions gl_options;
    gl_options.platform = vvs::render::parse_egl_platform(platform);
    vvs::render::GlContext gl(gl_options);
    vvs::cell::CellCameras cameras(cell, robot, gl);
    vvs::cell::TruthLog truth(truth_file);
    vvs::install_stop_signals();

    // The scene clock starts here; the script's clock here too, or at SIGUSR1.
    const std::int64_t t0 = vvs::monotonic_ns();
    std::atomic<std::int64_t> script_t0{on_signal ? -1 : t0};
    if (on_signal) std::signal(SIGUSR1, on_usr1);
    const auto script_time = [&](std::int64_t now) {
      std::int64_t s0 = script_t0.load(std::memory_order_relaxed);
      if (s0 < 0 && g_armed.load(std::memory_order_relaxed)) {
        std::int64_t expected = -1;
        script_t0.compare_exchange_strong(expected, now);
        s0 = script_t0.load(std::memory_order_relaxed);
      }
      return s0 < 0 ? -1.0 : static_cast<double>(now - s0) * 1e-9;
    };
    std::atomic<bool> stop{false};
    std::atomic<int> drive_events{0};
    // Simulated hardware keeps its own time: a starved simulator would look like
    // lost PDOs or a lost Modbus link to the master. Not granted (no privilege):
    // it runs anyway.
    const auto realtime = [&](const char* what) {
      const auto rt = vvs::rt::make_realtime({rt_priority, -1, false});
      if (!rt.problems.empty())
        std::fprintf(stderr, "cell-sim: %s not real-time: %s\n", what, rt.problems.c_str());
    };
    if (server) server->start([&] { realtime("Modbus gateway"); });
    std::string drive_error;  // set before drive_failed, read after
    std::atomic<bool> drive_failed{false};
    std::thread drive_thread([&] {
      if (!rack) return;  // the Modbus server runs its own thread
      try {
        realtime("drive loop");
        vvs::MonotonicClock clock;
        std::int64_t t = clock.now_ns();
        rack->power_on(t);
        // The drives' power states, logged as they change (checked every 100 ms):
        // a fault reaction of the drives themselves (a heartbeat consumer that
        // lost its master) shows here, whoever else is gone.
        std::string logged_states;
        std::uint64_t steps = 0;
        while (!stop.load(std::memory_order_relaxed)) {
          t += vvs::canopen::SimDriveRack::kStepPeriodNs;
          clock.sleep_until(t);
          const std::int64_t now = clock.now_ns();
          const double script_s = script_time(now);
          while (auto* e = script_s < 0 ? nullptr : vvs::cell::next_due(script.drive, script_s)) {
            if (e->kind == vvs::cell::CellEvent::Kind::drive_fault) {
              rack->inject_fault(e->joint, e->code);
            } else {
              rack->set_silent(e->joint, true);
            }
            drive_events.fetch_add(1, std::memory_order_relaxed);
          }
          rack->step(now);
          if (++steps % 400 == 0) {
            std::string states = rack->states();
            if (states != logged_states) {
              std::fprintf(stderr, "cell-sim: drives %s\n", states.c_str());
              logged_states = std::move(states);
            }
          }
          if (now - t > 50'000'000) t = now;  // far behind (a stopped process): no burst
        }
      } catch (const std::exception& e) {  // no exception may end a thread (std::terminate)
        drive_error = e.what();
        drive_failed = true;
      }
    });

    vvs::cell::CameraEffects effects;
    double occluded_until = -1, dark_until = -1;
    std::uint64_t frames = 0, dark_frames = 0;
    const auto frame_ns = static_cast<std::int64_t>(1e9 / cell.fps);
    std::int64_t due = t0;
    bool ready = false;
    std::string camera_error;
    try {
      while (!vvs::stop_requested() && !drive_failed) {
        const double scene_s = static_cast<double>(due - t0) * 1e-9;
        if (duration_s > 0 && scene_s > duration_s) break;
        const double script_s = script_time(due);
        if (gateway && script_s >= 0) {  // the gateway takes fault requests from any thread
          while (auto* e = vvs::cell::next_due(script.drive, script_s)) {
            gateway->request_fault(e->joint, e->code);
            drive_events.fetch_add(1, std::memory_order_relaxed);
          }
        }
        while (auto* e = script_s < 0 ? nullptr : vvs::cell::next_due(script.camera, script_s)) {
          if (e->kind == vvs::cell::CellEvent::Kind::camera_dropout) {
            dark_until = scene_s + e->duration_s;
          } else if (e->kind == vvs::cell::CellEvent::Kind::occlusion) {
            occluded_until = scene_s + e->duration_s;
          } else {
            effects.motion = e->motion;
            effects.motion_start_s = scene_s;
          }
        }
        effects.occluded = scene_s < occluded_until;
        while (vvs::monotonic_ns() < due && !vvs::stop_requested())
          std::this_thread::sleep_for(std::chrono::microseconds(500));
        if (joints->publishes() == 0) {
          cameras.heartbeat();  // the drives are not powered yet: no arm to show
        } else if (scene_s < dark_until) {
          cameras.heartbeat();  // the camera is dark, the writer alive
          ++dark_frames;
        } else {
          const auto sample = joints->read();
          truth.write(cameras.shoot(sample.position_rad, scene_s, effects));
          ++frames;
          if (!ready) {
            if (rack) {
              std::printf(
                  "cell-sim: ready, %zu drives on %zu buses, frames to %s at %.0f frames/s\n",
                  rack->drive_count(), rack->bus_count(), cameras.shm_name().c_str(), cell.fps);
            } else {
              std::printf(
                  "cell-sim: ready, 7 axes on a Modbus gateway at port %d, frames to %s at "
                  "%.0f frames/s\n",
                  server->port(), cameras.shm_name().c_str(), cell.fps);
            }
            std::fflush(stdout);
            ready = true;
          }
        }
        due += frame_ns;
        // Rendering slower than the frame rate: skip frames rather than burst.
        if (vvs::monotonic_ns() > due + frame_ns) due = vvs::monotonic_ns();
      }
    } catch (const std::exception& e) {  // the threads are stopped before it is reported
      camera_error = e.what();
    }
    stop = true;
    drive_thread.join();
    if (server) server->stop();
    if (drive_failed) throw std::runtime_error("drive simulation: " + drive_error);
    if (!camera_error.empty()) throw std::runtime_error("cameras: " + camera_error);
    const auto q = rack ? rack->joint_positions_rad() : gateway->joint_positions_rad();
    std::string states = "modbus";
    double following = 0;
    int power_offs = 0;
    if (rack) {
      states = rack->states();
      following = rack->max_following_error_rad();
      power_offs = rack->power_offs_while_moving();
    } else {
      for (int a = 0; a < 7; ++a) {
        following = std::max(following, gateway->axis(a).max_following_error() /
                                            std::abs(drives_cfg.scaling[0].counts_per_rad()));
        power_offs += gateway->axis(a).power_offs_while_moving();
      }
    }
    std::printf(
        "cell-sim: summary frames=%llu dark_frames=%llu drive_events=%d "
        "final_joints_deg=[%.4f, %.4f, %.4f, %.4f, %.4f, %.4f, %.4f] "
        "max_following_error_deg=%.4f power_offs_while_moving=%d states=%s\n",
        static_cast<unsigned long long>(frames), static_cast<unsigned long long>(dark_frames),
        drive_events.load(), q[0] / kDeg, q[1] / kDeg, q[2] / kDeg, q[3] / kDeg, q[4] / kDeg,
        q[5] / kDeg, q[6] / kDeg, following / kDeg, power_offs, states.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cell-sim: %s\n", e.what());
    return 2;
  }
}
