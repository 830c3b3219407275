#pragma once
// The CANopen master for CiA 402 drives in cyclic synchronous position mode,
// as a DriveSystem. One or more buses; each joint is one node.
//   configure()  not real-time: load budget, NMT reset communication, boot-up
//                of every node, SDO set-up (device type, CSP mode 0x6060 = 8,
//                interpolation period 0x60C2, PDO mapping RPDO1 = controlword +
//                0x607A, TPDO1 = statusword + 0x6064, both synchronous,
//                heartbeat producer 0x1017 and consumer of the master 0x1016,
//                (a node counts as alive while its heartbeats or TPDOs arrive),
//                following error window 0x6065), NMT start, first feedback.
//   activate()   not real-time: request_enable() and run the bus until every
//                drive is in operation enabled (throws naming the joint).
//   read()       real-time safe: drain the buses (TPDO, EMCY, heartbeat), check
//                heartbeat / PDO timeouts and bus state; measured positions.
//   write()      real-time safe: the set-points; on every bus cycle (SYNC
//                period, a multiple of the tick) the RPDOs, then SYNC, and the
//                master's heartbeat when due.
//   request_enable()  real-time safe: clear a latched fault; the following
//                bus cycles reset faulted drives (rising edge of controlword
//                bit 7) and step every drive through the power state machine,
//                holding its actual position.
// A fault (EMCY, a drive leaving operation, heartbeat loss, PDO loss, bus-off)
// is latched with its reason, and every drive still powered gets a quick stop.
// read()/write() do not allocate or throw; their only syscalls are the buses'.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "common/clock.hpp"
#include "hw/can/can_bus.hpp"
#include "hw/canopen/canopen.hpp"
#include "hw/canopen/canopen_config.hpp"
#include "hw/drives/cia402.hpp"
#include "hw/drives/drive_system.hpp"
#include "hw/drives/joint_scaling.hpp"

namespace vvs::canopen {

enum class FaultKind : std::uint8_t {
  none,
  emcy,              // a drive sent an emergency with this error code
  drive_fault,       // statusword says fault without an EMCY seen
  left_operation,    // a drive left operation enabled (quick stop, disabled)
  heartbeat_lost,    // no heartbeat (nor TPDO) within the consumer timeout
  node_reset,        // a boot-up or a non-operational NMT state while running
  pdo_lost,          // no TPDO for pdo_loss_cycles bus cycles
  bus_off,           // the bus went bus-off
  bus_disconnected,  // the bus (socketcand server, interface) went away
  enable_timeout,    // activate() did not reach operation enabled in time
  send_failed,       // the bus refused frames for pdo_loss_cycles cycles in a row
  bad_setpoint,      // a non-finite set-point was written
};

struct MasterStats {
  std::uint64_t bus_cycles = 0;
  std::uint64_t missed_pdos = 0;      // TPDOs that did not arrive by the next cycle
  std::uint64_t late_heartbeats = 0;  // heartbeats after a gap above the timeout (node alive)
  std::uint64_t emcy = 0;
  std::uint64_t error_frames = 0;
  std::uint64_t send_errors = 0;
};

class Cia402Master final : public drives::DriveSystem {
 public:
  Cia402Master(CanopenConfig config, std::array<drives::JointScaling, kin::kJoints> scaling,
               const kin::RobotModel& robot, std::vector<std::unique_ptr<can::CanBus>> buses,
               vvs::Clock& clock, double control_period_s);

  void configure() override;
  void activate() override;
  drives::DriveStatus read(drives::DriveFeedback& out) noexcept override;
  drives::DriveStatus write(const kin::Joints& position_rad) noexcept override;
  void request_enable() noexcept override;
  void deactivate() noexcept override;
  std::string fault_text() const override;
  drives::DriveCounters drive_counters() const noexcept override;

  MasterStats stats() const noexcept;
  drives::cia402::State drive_state(int joint) const noexcept;
  // "joint 1: node 1 on can0 \"sim CiA 402 drive\" vendor 0x00A5A5A5 product
  // 0x00000192 revision 0x00010000 serial 1001", a line per joint.
  std::string describe() const override;

 private:
  enum class Mode : std::uint8_t { unconfigured, idle, enabling, running, stopping };
  struct Joint {
    std::size_t bus = 0;
    std::uint8_t node = 0;
    drives::JointScaling scaling;
    std::string device_name;
    // CiA 301 identity (0x1018 subs 1-4): how many sub 0 announced (at most 4;
    // 0xFF: no such object) and how many of them were read.
    std::array<std::uint32_t, 4> identity{};
    std::uint8_t identity_announced = 0, identity_count = 0;
    // Feedback (RT thread only)
    std::uint16_t statusword = 0;
    std::int32_t position = 0, previous_position = 0;
    bool pdo_this_cycle = false;
    bool have_position = false;
    int missed_in_row = 0;
    std::int64_t last_heartbeat_ns = 0;
    std::int64_t last_alive_ns = 0;  // heartbeat or TPDO
    bool booted = false;             // boot-up message seen since the reset
    bool fresh = false;              // a TPDO arrived since request_enable()
    NmtState nmt = NmtState::unknown;
    std::uint16_t emcy_code = 0;
    // Command
    std::uint16_t controlword = 0;
    std::int32_t target = 0;
  };

  void dispatch(std::size_t bus, const can::CanFrame& f, std::int64_t now) noexcept;
  void bus_cycle(std::int64_t now) noexcept;
  // bus_cycle's parts: TPDOs missed since the last SYNC, each joint's RPDO, SYNC.
  void check_pdos_arrived(bool first_cycle) noexcept;
  void send_rpdo(int joint) noexcept;
  void send_sync() noexcept;
  void raise(FaultKind k, int joint, std::uint32_t detail) noexcept;
  void send(std::size_t bus, const can::CanFrame& f) noexcept;
  void pump_until(bool (Cia402Master::*done)() const, double timeout_s, const char* what);
  bool all_have_position() const;
  bool all_enabled() const;
  bool all_at_rest() const;
  void setup_node(Joint& j);

  CanopenConfig config_;
  const kin::RobotModel& robot_;
  std::vector<std::unique_ptr<can::CanBus>> buses_;
  vvs::Clock& clock_;
  double control_period_s_;
  int ticks_per_cycle_ = 1;
  std::array<Joint, kin::kJoints> joints_{};
  // node id -> joint, per bus (-1: not ours)
  std::vector<std::array<std::int8_t, 128>> node_joint_;

  Mode mode_ = Mode::unconfigured;
  std::int64_t ticks_ = 0;
  std::int64_t next_heartbeat_ns_ = 0;
  std::int64_t enabling_since_ns_ = 0;
  kin::Joints velocity_ = kin::Joints::Zero();

  // The latched fault, written by the RT thread, read by fault_text() on
  // another: kind, joint + 1 and detail packed in one word (never torn). The
  // fault a re-enable cleared stays readable, so its reason is not lost.
  static constexpr std::uint64_t pack(FaultKind k, int joint, std::uint32_t detail) noexcept {
    return std::uint64_t{static_cast<std::uint8_t>(k)} << 56 |
           std::uint64_t{static_cast<std::uint8_t>(joint + 1)} << 48 | detail;
  }
  static FaultKind kind_of(std::uint64_t f) noexcept { return static_cast<FaultKind>(f >> 56); }
  FaultKind fault_kind() const noexcept { return kind_of(fault_.load(std::memory_order_acquire)); }
  drives::DriveStatus status() const noexcept;
  std::atomic<std::uint64_t> fault_{0};
  std::atomic<std::uint64_t> last_fault_{0};
  std::vector<int> refused_in_row_;  // per bus: cycles with a refused frame
  std::vector<char> refused_rpdo_;   // per bus: an RPDO refused this cycle
  bool refused_this_cycle_ = false;
  // Below this speed an axis counts as standing still (rad/s): only then does a
  // quick-stopped drive get "disable voltage".
  static constexpr double kAtRest = 0.002;

  std::int64_t heartbeat_timeout_ns() const noexcept {
    return static_cast<std::int64_t>(config_.heartbeat_period_s *
                                     config_.heartbeat_timeout_periods * 1e9);
  }
  std::atomic<std::uint64_t> bus_cycles_{0}, missed_pdos_{0}, late_heartbeats_{0}, emcy_{0},
      error_frames_{0}, send_errors_{0};
};

}  // namespace vvs::canopen
