// cell-sim: the physical cell as one process, for the hardware-in-the-loop
// tests and the demo (../shared/DESIGN.md "Processes"):
//   drives   the seven CiA 402 drives of the servo-controller configuration
//            on their CAN buses (fakecan-hub), stepped every 250 µs on a
//            thread of their own (hw/canopen/sim_drive_rack.hpp);
//   cameras  the arm's pose from the drives' actual positions, ObjectM in the
//            grasp, ObjectF at rest or moving, rendered for the stereo rig at
//            the configured frame rate into shared memory (cell_cameras.hpp);
//   truth    one CSV line per published frame (truth_log.hpp);
//   script   drive faults, silent drives, camera dropouts, occlusion,
//            ObjectF leaving the view, at given times (cell_script.hpp).
//   cell-sim --cell hw/cells/paper-cell.yaml --controller-config servo-controller.yaml
//            [--script faults.yaml] [--truth truth.csv] [--duration 30]
// Prints "cell-sim: ready" once the drives are powered and the first frame is
// out, and on SIGINT / SIGTERM (or after --duration) a summary line.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <numbers>
#include <thread>

#include <CLI/CLI.hpp>

#include "common/clock.hpp"
#include "common/config_reader.hpp"
#include "common/process.hpp"
#include "controller/drives_config.hpp"
#include "controller/kinematics/robot_model.hpp"
#include "controller/rt/clock.hpp"
#include "controller/rt/rt_loop.hpp"
#include "hw/canopen/sim_drive_rack.hpp"
#include "hw/cell/cell_cameras.hpp"
#include "hw/cell/cell_config.hpp"
#include "hw/cell/cell_script.hpp"
#include "hw/cell/truth_log.hpp"

namespace {

constexpr double kDeg = std::numbers::pi / 180;

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cell-sim: the simulated cell (drives, arm, parts, stereo cameras)"};
  std::filesystem::path cell_file, controller_file, script_file, truth_file;
  double duration_s = 0;
  int rt_priority = 40;
  std::string platform = "auto";
  app.add_option("--cell", cell_file, "cell layout (hw/cells/*.yaml)")->required();
  app.add_option("--controller-config", controller_file,
                 "servo-controller YAML: its drives: section says which drives are where")
      ->required();
  app.add_option("--script", script_file, "faults and events at given times (YAML)");
  app.add_option("--truth", truth_file, "ground-truth CSV, one line per frame");
  app.add_option("--duration", duration_s, "stop after this many seconds (0: on a signal)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--rt-priority", rt_priority,
                 "SCHED_FIFO priority of the drive loop (0: none); below the controller's");
  app.add_option("--platform", platform, "EGL platform: auto | device | surfaceless");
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
    vvs::kin::Joints q0;
    for (int i = 0; i < 7; ++i) q0[i] = cell.start_joints_rad[static_cast<std::size_t>(i)];
    if (!robot.within_limits(q0))
      throw std::runtime_error(cell_file.string() + ": start_joints_deg: outside the joint limits");

    vvs::canopen::SimRackParams rp;
    rp.start_rad = cell.start_joints_rad;
    vvs::canopen::SimDriveRack rack(drives_cfg.canopen, drives_cfg.scaling, robot, rp);

    vvs::render::GlContextOptions gl_options;
    gl_options.platform = vvs::render::parse_egl_platform(platform);
    vvs::render::GlContext gl(gl_options);
    vvs::cell::CellCameras cameras(cell, robot, gl);
    vvs::cell::TruthLog truth(truth_file);
    vvs::install_stop_signals();

    // The scene clock: both loops count script times from here.
    const std::int64_t t0 = vvs::monotonic_ns();
    std::atomic<bool> stop{false};
    std::atomic<int> drive_events{0};
    std::thread drive_thread([&] {
      // Simulated hardware keeps its own time: a starved simulator would look like
      // lost PDOs to the master. Not granted (no privilege): it runs anyway.
      const auto rt = vvs::rt::make_realtime({rt_priority, -1, false});
      if (!rt.problems.empty())
        std::fprintf(stderr, "cell-sim: drive loop not real-time: %s\n", rt.problems.c_str());
      vvs::rt::MonotonicClock clock;
      std::int64_t t = clock.now_ns();
      rack.power_on(t);
      while (!stop.load(std::memory_order_relaxed)) {
        t += vvs::canopen::SimDriveRack::kStepPeriodNs;
        clock.sleep_until(t);
        const std::int64_t now = clock.now_ns();
        const double scene_s = static_cast<double>(now - t0) * 1e-9;
        while (auto* e = vvs::cell::next_due(script.drive, scene_s)) {
          if (e->kind == vvs::cell::CellEvent::Kind::kDriveFault) {
            rack.inject_fault(e->joint, e->code);
          } else {
            rack.set_silent(e->joint, true);
          }
          drive_events.fetch_add(1, std::memory_order_relaxed);
        }
        rack.step(now);
        if (now - t > 50'000'000) t = now;  // far behind (a stopped process): no burst
      }
    });

    vvs::cell::CameraEffects effects;
    double occluded_until = -1, dark_until = -1;
    std::uint64_t frames = 0, dark_frames = 0;
    const auto frame_ns = static_cast<std::int64_t>(1e9 / cell.fps);
    std::int64_t due = t0;
    bool ready = false;
    while (!vvs::stop_requested()) {
      const double scene_s = static_cast<double>(due - t0) * 1e-9;
      if (duration_s > 0 && scene_s > duration_s) break;
      while (auto* e = vvs::cell::next_due(script.camera, scene_s)) {
        if (e->kind == vvs::cell::CellEvent::Kind::kCameraDropout) {
          dark_until = scene_s + e->duration_s;
        } else if (e->kind == vvs::cell::CellEvent::Kind::kOcclusion) {
          occluded_until = scene_s + e->duration_s;
        } else {
          effects.motion = e->motion;
          effects.motion_start_s = scene_s;
        }
      }
      effects.occluded = scene_s < occluded_until;
      while (vvs::monotonic_ns() < due && !vvs::stop_requested())
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      if (scene_s < dark_until) {
        cameras.heartbeat();  // the camera is dark, the writer alive
        ++dark_frames;
      } else {
        const auto sample = rack.snapshot().read();
        truth.write(cameras.shoot(sample.position_rad, scene_s, effects));
        ++frames;
        if (!ready) {
          std::printf("cell-sim: ready, %zu drives on %zu buses, frames to %s at %.0f frames/s\n",
                      rack.drive_count(), rack.bus_count(), cameras.shm_name().c_str(), cell.fps);
          std::fflush(stdout);
          ready = true;
        }
      }
      due += frame_ns;
      // Rendering slower than the frame rate: skip frames rather than burst.
      if (vvs::monotonic_ns() > due + frame_ns) due = vvs::monotonic_ns();
    }
    stop = true;
    drive_thread.join();
    const auto q = rack.joint_positions_rad();
    std::printf(
        "cell-sim: summary frames=%llu dark_frames=%llu drive_events=%d "
        "final_joints_deg=[%.4f, %.4f, %.4f, %.4f, %.4f, %.4f, %.4f] "
        "max_following_error_deg=%.4f power_offs_while_moving=%d states=%s\n",
        static_cast<unsigned long long>(frames), static_cast<unsigned long long>(dark_frames),
        drive_events.load(), q[0] / kDeg, q[1] / kDeg, q[2] / kDeg, q[3] / kDeg, q[4] / kDeg,
        q[5] / kDeg, q[6] / kDeg, rack.max_following_error_rad() / kDeg,
        rack.power_offs_while_moving(), rack.states().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cell-sim: %s\n", e.what());
    return 2;
  }
}
