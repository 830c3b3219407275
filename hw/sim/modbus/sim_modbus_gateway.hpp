#pragma once
// The simulated multi-axis Modbus drive gateway that sim-modbus-drives serves
// and cell-sim hosts in-process: up to kMaxAxes CiA 402 axes (SimAxis, CSP)
// behind the register map of hw/modbus/register_map.hpp (docs/protocol.md,
// "Modbus register map"), with the link watchdog and fault injection.
//   SimModbusGateway: the registers and the axes. No I/O; time is the caller's.
//   SimModbusServer:  serves one gateway over Modbus TCP (one client at a time)
//                     or RTU, one poll iteration at a time or in a thread of its
//                     own (start() / stop()). It frames requests as a gateway
//                     does (TCP by the MBAP length, RTU by the silent interval,
//                     CRC checked, other slaves' frames ignored); libmodbus
//                     builds the answers.
// Neither is real-time code (they stand in for hardware). One poll iteration
// blocks for at most 1 ms plus the time one request takes to arrive (TCP: 50 ms
// between its segments; RTU: 256 characters and t3.5), plus the answer delay
// while misbehaving (the axes are not advanced meanwhile: a stalled gateway).
//
// Threads: a gateway belongs to the thread that advances it (the server's, once
// started); from other threads only snapshot(), request_fault() and
// request_configured_fault() may be used (lock-free; the requests are also
// async-signal-safe, for SIGUSR1).

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "common/units.hpp"
#include "hw/drives/joint_scaling.hpp"
#include "hw/modbus/register_map.hpp"
#include "hw/sim/axis/joint_snapshot.hpp"
#include "hw/sim/axis/sim_axis.hpp"

namespace vvs::modbus {

// Event lines ("watchdog: ...", "axis 3: fault ... injected", "client
// connected", ...), without a prefix; called on the gateway's / server's thread.
using SimLog = std::function<void(const std::string& line)>;

struct SimGatewayParams {
  int axes = 7;  // 1..kMaxAxes
  std::uint16_t address_offset = 0;
  WordOrder word_order = WordOrder::high_first;
  double watchdog_s = 0.1;  // quick stop after this long without a command write (0: off)
  // The configured fault: axis `fault_axis` (1-based; 0: none) raises
  // `fault_code` once after `fault_after_s` in operation enabled (< 0: only on
  // request_configured_fault()); persistent: once raised (timed or on
  // request) it comes back after every reset (a broken encoder).
  int fault_axis = 0;
  std::uint16_t fault_code = 0xFF00;
  double fault_after_s = -1;
  bool fault_persistent = false;

  // Every axis's angle <-> counts (sim-modbus-drives: direction +1, offset 0).
  drives::JointScaling scaling;
  std::vector<double> start_rad;  // one per axis; empty: all at 0
  // One per axis (at least `axes`); the default: the iiwa's joints, the 8th as the 7th.
  std::vector<double> max_velocity_rad_s = {
      85 * vvs::kRadPerDeg,  85 * vvs::kRadPerDeg,  100 * vvs::kRadPerDeg, 75 * vvs::kRadPerDeg,
      130 * vvs::kRadPerDeg, 135 * vvs::kRadPerDeg, 135 * vvs::kRadPerDeg, 135 * vvs::kRadPerDeg};
  double max_acceleration_rad_s2 = 500 * vvs::kRadPerDeg;
  double lag_s = 0.004;             // position-loop time constant
  double following_window_rad = 0;  // 0: no supervision
};

class SimModbusGateway {
 public:
  // Throws std::invalid_argument for axes outside 1..kMaxAxes, a fault axis
  // beyond them, or too few start angles / speed limits. Not real-time.
  explicit SimModbusGateway(const SimGatewayParams& p, SimLog log_sink = {});

  // Real time up to `now_ns`: the axes (in steps of at most 0.5 ms; after a
  // stall at most 1 s is caught up), the watchdog, the injected faults; then
  // the snapshot is published. The first call starts the gateway's clock.
  void advance(std::int64_t now_ns);
  // Checks a Modbus request's PDU (function code first, as framed by the
  // link: no MBAP header, address or CRC) in the order the Modbus application
  // protocol gives (function, quantities and length, addresses) and applies
  // what it writes to the axes. Returns 0 if it may be answered from
  // registers(), else the Modbus exception code (01, 03 or 02).
  int apply(std::span<const std::uint8_t> pdu, std::int64_t now_ns);
  // The read-only registers from the axes (statuswords, positions, error codes, modes).
  void refresh() noexcept;
  // The whole map, relative register 0 first (absolute address_offset).
  std::span<const std::uint16_t, reg::kMapSize> registers() const noexcept { return regs_; }

  // At once, on the gateway's thread; 0-based axis. Throws std::out_of_range.
  void inject_fault(int axis, std::uint16_t error_code);
  // From any thread or a signal handler: raised at the next advance(). One
  // request is pending at most (a newer one replaces it). 0-based axis; an
  // axis out of range is ignored there.
  void request_fault(int axis, std::uint16_t error_code) noexcept;
  // The configured fault (fault_axis / fault_code) at the next advance(), as
  // sim-modbus-drives' SIGUSR1. Kept pending while no fault axis is configured.
  void request_configured_fault() noexcept { configured_fault_.store(true); }

  // Angles through the scaling, from the axes' exact positions. 0-based axis.
  double axis_position_rad(int axis) const;
  double axis_velocity_rad_s(int axis) const;
  // Axes 0..6 as joints 1..7 (a missing axis reads 0, an 8th is left out).
  std::array<double, drives::kSnapshotJoints> joint_positions_rad() const noexcept;
  std::array<double, drives::kSnapshotJoints> joint_velocities_rad_s() const noexcept;
  const drives::JointSnapshot& snapshot() const noexcept { return snapshot_; }

  const drives::SimAxis& axis(int a) const;
  const SimGatewayParams& params() const noexcept { return p_; }
  std::uint64_t requests() const noexcept { return requests_; }
  std::uint64_t watchdog_stops() const noexcept { return watchdog_stops_; }
  std::int64_t last_command_ns() const noexcept { return last_command_ns_; }

 private:
  void fault(std::size_t axis, std::uint16_t code);
  void keep_persistent_fault() noexcept;
  void publish(std::int64_t now_ns) noexcept;
  bool readable(int rel) const noexcept;
  bool writable(int rel) const noexcept;
  void say(const std::string& line) const {
    if (log_) log_(line);
  }

  SimGatewayParams p_;
  SimLog log_;
  RegisterMap map_;
  std::array<std::uint16_t, reg::kMapSize> regs_{};
  std::vector<drives::SimAxis> axes_;
  std::vector<double> enabled_s_;  // time each axis has spent in operation enabled
  std::int64_t last_step_ns_ = 0, last_command_ns_ = 0;
  bool fault_done_ = false;    // the timed fault has fired (it fires once)
  bool fault_raised_ = false;  // the configured fault has been raised, timed or on request
  std::uint64_t requests_ = 0, watchdog_stops_ = 0;
  std::atomic<bool> configured_fault_{false};
  std::atomic<std::uint32_t> requested_fault_{0};  // (axis + 1) << 16 | code; 0: none
  drives::JointSnapshot snapshot_;
};

// Where the server listens: TCP unless `rtu` names a serial device.
struct SimModbusLink {
  std::string address = "127.0.0.1";  // TCP: IPv4 address to listen on
  int port = 1502;                    // TCP: 0 lets the kernel pick (see port())
  std::string rtu;                    // RTU: serial device, e.g. /dev/pts/3
  int baud = 115200;
  char parity = 'E';  // 'N', 'E' or 'O'
  int stop_bits = 1;
  int slave_id = 1;
  // A misbehaving gateway, for testing masters, while misbehaving (from the
  // start, or from set_misbehaving()): every answer this late, and/or every
  // request refused with this exception code (not carried out).
  double answer_delay_s = 0;
  int refuse_with = 0;  // 0: none; else 1..11
  bool misbehave_from_start = true;
};

class SimModbusServer {
 public:
  // Listens (TCP) or opens the line (RTU) and says so through `log`:
  // "listening on HOST:PORT" and "serving N axes, one client at a time", or
  // "serving RTU on DEVICE (...)". Throws std::runtime_error ("cannot listen
  // on ...", "cannot open ...") if it cannot. The gateway must outlive it.
  SimModbusServer(SimModbusGateway& gateway, const SimModbusLink& link, SimLog log_sink = {});
  ~SimModbusServer();
  SimModbusServer(const SimModbusServer&) = delete;
  SimModbusServer& operator=(const SimModbusServer&) = delete;

  // One iteration: advance the gateway, wait up to 1 ms for the client or a
  // new connection, answer one request or accept / drop a client. False if
  // polling failed for good (the loop should end). Not while started.
  bool poll_once();
  // poll_once() in a thread of its own until stop() (or a failed poll).
  // `on_thread` runs first on the server thread (cell-sim makes it real-time there).
  void start(std::function<void()> on_thread = {});
  void stop();  // joins; safe to call when not started

  int port() const noexcept;  // TCP: the port bound (0 for RTU)
  // Starts / ends the link's misbehaviour (answer_delay_s, refuse_with). Any
  // thread, async-signal-safe.
  void set_misbehaving(bool on) noexcept;
  bool misbehaving() const noexcept;
  // "summary requests=N exceptions=N ignored=N watchdog_stops=N clients=N"
  // (ignored: RTU frames with a bad CRC or for another slave; not while started).
  std::string summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vvs::modbus
