#pragma once
// Shared set-up of the ModbusDrives tests: the cell's robot (limits), default
// scaling, a test config for a simulator on a port, and a fixed-period loop
// standing in for the controller's tick.

#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <string>
#include <thread>

#include "controller/kinematics/robot_model.hpp"
#include "hw/drives/joint_scaling.hpp"
#include "hw/modbus/modbus_drives.hpp"

namespace vvs::test {

inline kin::RobotModel cell_robot() {
  return kin::load_robot(VVS_SOURCE_DIR "/hw/models/robots/iiwa14.yaml");
}

inline std::array<drives::JointScaling, kin::kJoints> default_scaling() {
  return {};
}

// Generous timeouts: the failure guards of a noisy shared machine, not timing claims.
inline modbus::ModbusConfig tcp_config(int port) {
  modbus::ModbusConfig c;
  c.uri = "tcp://127.0.0.1:" + std::to_string(port);
  c.cycle_s = 0.002;
  c.response_timeout_s = 0.1;
  c.byte_timeout_s = 0.02;
  c.link_lost_s = 1.0;
  c.activate_timeout_s = 5;
  c.reconnect_s = 0.05;
  return c;
}

// Calls `tick(t_s, feedback)` every `period_s` for `duration_s` (or until it
// returns false) with absolute sleeps, as the controller's loop would.
// configure() + activate(); returns where the axes stand (the position to hold).
inline kin::Joints enable_and_hold(modbus::ModbusDrives& d) {
  d.configure();
  d.activate();
  drives::DriveFeedback fb;
  (void)d.read(fb);
  return fb.position_rad;
}

inline void run_ticks(modbus::ModbusDrives& d, double period_s, double duration_s,
                      const std::function<bool(double, const drives::DriveFeedback&)>& tick) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  auto next = start;
  drives::DriveFeedback fb;
  for (;;) {
    const double t = std::chrono::duration<double>(clock::now() - start).count();
    if (t > duration_s) return;
    (void)d.read(fb);
    if (!tick(t, fb)) return;
    next += std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(period_s));
    std::this_thread::sleep_until(next);
  }
}

// Polls read() until `want` (true) or the timeout (false).
inline bool wait_status(modbus::ModbusDrives& d, drives::DriveStatus want, double timeout_s) {
  bool got = false;
  run_ticks(d, 0.002, timeout_s, [&](double, const drives::DriveFeedback& fb) {
    got = fb.status == want;
    return !got;
  });
  return got;
}

}  // namespace vvs::test
