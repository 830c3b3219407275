#include "hw/canopen/cia402_master.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "hw/canopen/sdo_client.hpp"

namespace vvs::canopen {

using drives::DriveStatus;
namespace cia402 = drives::cia402;

Cia402Master::Cia402Master(CanopenConfig config,
                           std::array<drives::JointScaling, kin::kJoints> scaling,
                           const kin::RobotModel& robot,
                           std::vector<std::unique_ptr<can::CanBus>> buses, vvs::Clock& clock,
                           double control_period_s)
    : config_(std::move(config)),
      robot_(robot),
      buses_(std::move(buses)),
      clock_(clock),
      control_period_s_(control_period_s) {
  config_.validate(control_period_s_, robot_, scaling);
  if (buses_.size() != config_.buses.size())
    throw std::invalid_argument("canopen: " + std::to_string(config_.buses.size()) +
                                " buses configured but " + std::to_string(buses_.size()) +
                                " given");
  ticks_per_cycle_ = static_cast<int>(std::lround(config_.sync_period_s / control_period_s_));
  node_joint_.assign(buses_.size(), {});
  refused_in_row_.assign(buses_.size(), 0);
  refused_rpdo_.assign(buses_.size(), 0);
  for (auto& m : node_joint_) m.fill(-1);
  for (std::size_t b = 0; b < config_.buses.size(); ++b) {
    for (std::size_t k = 0; k < config_.buses[b].joints.size(); ++k) {
      const int j = config_.buses[b].joints[k];
      auto& jt = joints_[static_cast<std::size_t>(j)];
      jt.bus = b;
      jt.node = config_.buses[b].node_ids[k];
      jt.scaling = scaling[static_cast<std::size_t>(j)];
      node_joint_[b][jt.node] = static_cast<std::int8_t>(j);
    }
  }
}

void Cia402Master::send(std::size_t bus, const can::CanFrame& f) noexcept {
  const auto s = buses_[bus]->send(f);
  if (s == can::SendStatus::ok) return;
  send_errors_.fetch_add(1, std::memory_order_relaxed);
  refused_this_cycle_ = true;
  if (s == can::SendStatus::bus_off) raise(FaultKind::bus_off, -1, static_cast<std::uint32_t>(bus));
  if (s == can::SendStatus::disconnected)
    raise(FaultKind::bus_disconnected, -1, static_cast<std::uint32_t>(bus));
}

void Cia402Master::raise(FaultKind k, int joint, std::uint32_t detail) noexcept {
  if (mode_ == Mode::unconfigured || fault_kind() != FaultKind::none)
    return;  // the first fault is the reason; later ones are its consequences
  fault_.store(pack(k, joint, detail), std::memory_order_release);
  if (mode_ == Mode::running || mode_ == Mode::enabling) mode_ = Mode::stopping;
}

void Cia402Master::dispatch(std::size_t bus, const can::CanFrame& f, std::int64_t now) noexcept {
  if (f.error) {
    error_frames_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (f.extended || f.remote) return;
  const std::uint32_t function = f.id & 0x780;
  const std::uint32_t node = f.id & 0x7F;
  const int ji = node_joint_[bus][node];
  if (ji < 0) return;
  Joint& j = joints_[static_cast<std::size_t>(ji)];
  if (function == kTpdo1Base && f.length >= 6) {
    const std::int32_t pos = static_cast<std::int32_t>(get_u32(&f.data[2]));
    if (j.have_position) {
      const double dt = config_.sync_period_s * (1 + j.missed_in_row);
      const auto moved = static_cast<double>(std::int64_t{pos} - j.position);
      velocity_[ji] = moved / j.scaling.counts_per_rad() / dt;
    }
    j.fresh = true;
    j.statusword = get_u16(&f.data[0]);
    j.last_alive_ns = now;
    j.position = pos;
    j.have_position = true;
    j.pdo_this_cycle = true;
  } else if (function == kEmcyBase && node != 0 && f.length >= 2) {
    emcy_.fetch_add(1, std::memory_order_relaxed);
    const std::uint16_t code = get_u16(&f.data[0]);
    if (code != 0) {  // 0x0000: "error reset or no error"
      j.emcy_code = code;
      raise(FaultKind::emcy, ji, code);
    }
  } else if (function == kHeartbeatBase && f.length >= 1) {
    if (j.last_heartbeat_ns != 0 && now - j.last_heartbeat_ns > heartbeat_timeout_ns())
      late_heartbeats_.fetch_add(1, std::memory_order_relaxed);  // lost ones, node alive
    j.last_heartbeat_ns = j.last_alive_ns = now;
    j.nmt = static_cast<NmtState>(f.data[0] & 0x7F);
    if (j.nmt == NmtState::boot_up) j.booted = true;
    const bool moving = mode_ == Mode::enabling || mode_ == Mode::running;
    if (j.nmt == NmtState::boot_up || j.nmt == NmtState::stopped ||
        (moving && j.nmt != NmtState::operational))
      raise(FaultKind::node_reset, ji, static_cast<std::uint32_t>(j.nmt));
  }
}

DriveStatus Cia402Master::read(drives::DriveFeedback& out) noexcept {
  const std::int64_t now = clock_.now_ns();
  can::CanFrame f;
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    // Bounded: a babbling bus cannot stall the tick.
    for (int n = 0; n < 512 && buses_[b]->receive(f); ++n) dispatch(b, f, now);
    const auto st = buses_[b]->state();
    if (st == can::BusState::bus_off) raise(FaultKind::bus_off, -1, static_cast<std::uint32_t>(b));
    if (st == can::BusState::disconnected)
      raise(FaultKind::bus_disconnected, -1, static_cast<std::uint32_t>(b));
  }
  if (mode_ != Mode::unconfigured) {
    // Heartbeat consumer. A TPDO also proves the node alive, so that lost
    // heartbeat frames alone (a noisy bus) do not stop the arm; they are counted.
    const std::int64_t timeout = heartbeat_timeout_ns();
    for (int ji = 0; ji < kin::kJoints; ++ji) {
      const Joint& j = joints_[static_cast<std::size_t>(ji)];
      if (now - j.last_alive_ns > timeout)
        raise(FaultKind::heartbeat_lost, ji,
              static_cast<std::uint32_t>((now - j.last_alive_ns) / 1'000'000));
    }
  }
  if (mode_ == Mode::running) {
    for (int ji = 0; ji < kin::kJoints; ++ji) {
      const Joint& j = joints_[static_cast<std::size_t>(ji)];
      const auto st = cia402::decode_state(j.statusword);
      if (st == cia402::State::operation_enabled) continue;
      if (st == cia402::State::fault || st == cia402::State::fault_reaction_active)
        raise(FaultKind::drive_fault, ji, static_cast<std::uint32_t>(st));
      else
        raise(FaultKind::left_operation, ji, static_cast<std::uint32_t>(st));
    }
  } else if (mode_ == Mode::enabling) {
    if (all_enabled()) {
      mode_ = Mode::running;
    } else if (now - enabling_since_ns_ >
               static_cast<std::int64_t>(config_.enable_timeout_s * 1e9)) {
      for (int ji = 0; ji < kin::kJoints; ++ji) {
        const auto st = cia402::decode_state(joints_[static_cast<std::size_t>(ji)].statusword);
        if (st != cia402::State::operation_enabled) {
          raise(FaultKind::enable_timeout, ji, static_cast<std::uint32_t>(st));
          break;
        }
      }
    }
  }
  for (int ji = 0; ji < kin::kJoints; ++ji) {
    const Joint& j = joints_[static_cast<std::size_t>(ji)];
    out.position_rad[ji] = j.have_position ? j.scaling.to_rad(j.position) : NAN;
  }
  out.velocity_rad_s = velocity_;
  out.status = status();
  return out.status;
}

// One meaning for read() and write(): a lost bus or node is bus_lost, any
// other latched fault is fault.
DriveStatus Cia402Master::status() const noexcept {
  const FaultKind k = fault_kind();
  if (k == FaultKind::bus_off || k == FaultKind::bus_disconnected || k == FaultKind::pdo_lost ||
      k == FaultKind::heartbeat_lost)
    return DriveStatus::bus_lost;
  if (k != FaultKind::none) return DriveStatus::fault;
  return mode_ == Mode::running ? DriveStatus::ok : DriveStatus::not_active;
}

void Cia402Master::bus_cycle(std::int64_t now) noexcept {
  bus_cycles_.fetch_add(1, std::memory_order_relaxed);
  check_pdos_arrived(bus_cycles_.load(std::memory_order_relaxed) == 1);
  for (int ji = 0; ji < kin::kJoints; ++ji) send_rpdo(ji);
  send_sync();
  if (now >= next_heartbeat_ns_) {
    auto hb = make_frame(kHeartbeatBase + config_.master_node_id, 1);
    hb.data[0] = static_cast<std::uint8_t>(NmtState::operational);
    for (std::size_t b = 0; b < buses_.size(); ++b) send(b, hb);
    // Twice per period: the drives' consumers watch this heartbeat alone (CiA
    // 301), and one lost frame must not stop a drive.
    const auto period = static_cast<std::int64_t>(config_.heartbeat_period_s * 0.5e9);
    next_heartbeat_ns_ = std::max(next_heartbeat_ns_ + period, now);
  }
}

// Each SYNC asks every drive for a TPDO; it should be here by the next one.
void Cia402Master::check_pdos_arrived(bool first_cycle) noexcept {
  for (int ji = 0; ji < kin::kJoints; ++ji) {
    Joint& j = joints_[static_cast<std::size_t>(ji)];
    if (!first_cycle) {
      if (j.pdo_this_cycle) {
        j.missed_in_row = 0;
      } else {
        missed_pdos_.fetch_add(1, std::memory_order_relaxed);
        if (++j.missed_in_row >= config_.pdo_loss_cycles)
          raise(FaultKind::pdo_lost, ji, static_cast<std::uint32_t>(j.missed_in_row));
      }
    }
    j.pdo_this_cycle = false;
  }
}

// Joint ji's controlword for the master's mode (the power state machine
// while enabling) and its target, in its RPDO.
void Cia402Master::send_rpdo(int ji) noexcept {
  Joint& j = joints_[static_cast<std::size_t>(ji)];
  const auto st = cia402::decode_state(j.statusword);
  switch (mode_) {
    case Mode::running:
      j.controlword = cia402::kCmdEnableOperation;
      break;
    case Mode::enabling:
      j.target = j.position;  // hold where it stands until the core takes over
      if (st == cia402::State::fault)
        j.controlword =
            (j.controlword & 0x80) ? cia402::kCmdDisableVoltage : cia402::kCmdFaultReset;
      else if (st == cia402::State::quick_stop_active && std::abs(velocity_[ji]) > kAtRest)
        j.controlword = cia402::kCmdQuickStop;  // still braking: power stays on
      else
        j.controlword = cia402::next_command_towards_enabled(st);
      break;
    case Mode::stopping:
      j.target = j.position;
      j.controlword = cia402::kCmdQuickStop;
      break;
    default:
      j.target = j.position;
      j.controlword = cia402::kCmdDisableVoltage;
      break;
  }
  auto f = make_frame(kRpdo1Base + j.node, 6);
  put_u16(&f.data[0], j.controlword);
  put_u32(&f.data[2], static_cast<std::uint32_t>(j.target));
  refused_this_cycle_ = false;
  send(j.bus, f);
  if (refused_this_cycle_) refused_rpdo_[j.bus] = 1;
}

// SYNC on every bus; a bus that refuses frames for pdo_loss_cycles in a row
// (its RPDOs or its SYNC: either would leave a drive on a stale target) faults.
void Cia402Master::send_sync() noexcept {
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    refused_this_cycle_ = false;
    send(b, make_frame(kSyncId, 0));
    refused_in_row_[b] = refused_this_cycle_ || refused_rpdo_[b] ? refused_in_row_[b] + 1 : 0;
    refused_rpdo_[b] = 0;
    if (refused_in_row_[b] >= config_.pdo_loss_cycles)
      raise(FaultKind::send_failed, -1, static_cast<std::uint32_t>(b));
  }
}

DriveStatus Cia402Master::write(const kin::Joints& position_rad) noexcept {
  if (mode_ == Mode::running) {
    if (position_rad.allFinite()) {
      for (int ji = 0; ji < kin::kJoints; ++ji) {
        Joint& j = joints_[static_cast<std::size_t>(ji)];
        j.target = j.scaling.to_counts(position_rad[ji]);
      }
    } else {
      raise(FaultKind::bad_setpoint, -1, 0);  // keep the targets; stop
    }
  }
  if (mode_ != Mode::unconfigured && ++ticks_ % ticks_per_cycle_ == 0) bus_cycle(clock_.now_ns());
  return status();
}

void Cia402Master::request_enable() noexcept {
  if (mode_ == Mode::unconfigured || mode_ == Mode::running) return;
  if (const std::uint64_t f = fault_.exchange(0, std::memory_order_acq_rel); f != 0)
    last_fault_.store(f, std::memory_order_release);
  enabling_since_ns_ = clock_.now_ns();
  for (auto& j : joints_) {
    j.missed_in_row = 0;
    j.emcy_code = 0;
    j.fresh = false;                       // only statuswords from now on count
    j.last_alive_ns = enabling_since_ns_;  // the consumer starts afresh
  }
  for (auto& r : refused_in_row_) r = 0;
  mode_ = Mode::enabling;
}

bool Cia402Master::all_have_position() const {
  for (const auto& j : joints_)
    if (!j.have_position || j.nmt != NmtState::operational) return false;
  return true;
}

bool Cia402Master::all_enabled() const {
  for (const auto& j : joints_)
    if (!j.fresh || cia402::decode_state(j.statusword) != cia402::State::operation_enabled)
      return false;
  return true;
}

bool Cia402Master::all_at_rest() const {
  for (int ji = 0; ji < kin::kJoints; ++ji) {
    const auto st = cia402::decode_state(joints_[static_cast<std::size_t>(ji)].statusword);
    const bool powered = st == cia402::State::operation_enabled ||
                         st == cia402::State::quick_stop_active ||
                         st == cia402::State::fault_reaction_active;
    if (powered && std::abs(velocity_[ji]) > kAtRest) return false;
  }
  return true;
}

void Cia402Master::pump_until(bool (Cia402Master::*done)() const, double timeout_s,
                              const char* what) {
  const std::int64_t start = clock_.now_ns();
  const auto period = static_cast<std::int64_t>(control_period_s_ * 1e9);
  std::int64_t t = start;
  drives::DriveFeedback fb;
  for (;;) {
    (void)read(fb);
    if (fault_kind() != FaultKind::none) throw std::runtime_error(fault_text());
    if ((this->*done)()) return;
    if (clock_.now_ns() - start > static_cast<std::int64_t>(timeout_s * 1e9)) {
      std::string missing;
      for (int ji = 0; ji < kin::kJoints; ++ji) {
        const Joint& j = joints_[static_cast<std::size_t>(ji)];
        const bool ok = (done == &Cia402Master::all_enabled)
                            ? cia402::decode_state(j.statusword) == cia402::State::operation_enabled
                            : j.have_position && j.nmt == NmtState::operational;
        if (!ok)
          missing += " joint " + std::to_string(ji + 1) + " (node " + std::to_string(j.node) +
                     " on " + buses_[j.bus]->name() + ", NMT " + nmt_state_name(j.nmt) + ", " +
                     cia402::state_name(cia402::decode_state(j.statusword)) + ")";
      }
      throw std::runtime_error(std::string("canopen: ") + what + " within " +
                               std::to_string(static_cast<int>(timeout_s * 1e3)) +
                               " ms; missing:" + missing);
    }
    (void)write(fb.position_rad);
    t += period;
    clock_.sleep_until(t);
  }
}

void Cia402Master::setup_node(Joint& j) {
  const std::size_t b = j.bus;
  SdoClient sdo(
      *buses_[b], clock_, [this, b](const can::CanFrame& f) { dispatch(b, f, clock_.now_ns()); },
      SdoOptions{static_cast<std::int64_t>(config_.sdo_timeout_s * 1e9), config_.sdo_retries,
                 100'000});
  const std::uint8_t n = j.node;
  const std::uint32_t device_type = sdo.read_u32(n, 0x1000, 0);
  if ((device_type & 0xFFFF) != 402) {
    char b2[96];
    std::snprintf(b2, sizeof b2, "node %u is not a CiA 402 drive (device type 0x%08X)", n,
                  device_type);
    throw std::runtime_error(b2);
  }
  try {
    j.device_name = sdo.read_string(n, 0x1008, 0);
  } catch (const SdoError& e) {
    if (e.abort_code() == 0) throw;  // optional object; but a silent node is an error
  }
  // The identity (mandatory in CiA 301, sub 1 at least), for the log: which
  // drive, which firmware. A drive without it is named, not refused.
  j.identity_count = j.identity_announced = 0;
  try {
    j.identity_announced =
        static_cast<std::uint8_t>(std::min<std::uint32_t>(sdo.read_u32(n, 0x1018, 0), 4));
    for (std::uint8_t s = 1; s <= j.identity_announced; ++s) {
      j.identity[s - 1] = sdo.read_u32(n, 0x1018, s);
      j.identity_count = s;
    }
  } catch (const SdoError& e) {
    if (e.abort_code() == 0) throw;                              // aborted: what was read is kept
    if (j.identity_announced == 0) j.identity_announced = 0xFF;  // no object at all
  }
  sdo.write_u8(n, cia402::kModesOfOperation, 0, static_cast<std::uint8_t>(cia402::kModeCsp));
  std::uint8_t value = 0;
  std::int8_t exponent = 0;
  interpolation_period_code(config_.sync_period_s, value, exponent);  // validated: exact
  sdo.write_u8(n, cia402::kInterpolationPeriod, 1, value);
  sdo.write_u8(n, cia402::kInterpolationPeriod, 2, static_cast<std::uint8_t>(exponent));
  sdo.write_u32(n, cia402::kFollowingErrorWindow, 0,
                static_cast<std::uint32_t>(std::lround(config_.following_error_rad *
                                                       std::abs(j.scaling.counts_per_rad()))));
  // PDO mapping (CiA 301): disable, clear, map, count, transmission type, enable.
  const std::uint32_t rpdo = kRpdo1Base + n, tpdo = kTpdo1Base + n;
  sdo.write_u32(n, 0x1400, 1, 0x80000000u | rpdo);
  sdo.write_u8(n, 0x1600, 0, 0);
  sdo.write_u32(n, 0x1600, 1, 0x60400010);  // controlword, 16 bit
  sdo.write_u32(n, 0x1600, 2, 0x607A0020);  // target position, 32 bit
  sdo.write_u8(n, 0x1600, 0, 2);
  sdo.write_u8(n, 0x1400, 2, 1);  // synchronous: applied at the next SYNC
  sdo.write_u32(n, 0x1400, 1, rpdo);
  sdo.write_u32(n, 0x1800, 1, 0x80000000u | tpdo);
  sdo.write_u8(n, 0x1A00, 0, 0);
  sdo.write_u32(n, 0x1A00, 1, 0x60410010);  // statusword
  sdo.write_u32(n, 0x1A00, 2, 0x60640020);  // position actual value
  sdo.write_u8(n, 0x1A00, 0, 2);
  sdo.write_u8(n, 0x1800, 2, 1);  // synchronous, every SYNC
  sdo.write_u32(n, 0x1800, 1, tpdo);
  // PDOs 2-4 switched off: a drive's defaults would add traffic the budget does not count.
  for (std::uint16_t k = 1; k <= 3; ++k) {
    for (const auto& [comm, base] : {std::pair{std::uint16_t(0x1400 + k), 0x200u + 0x100u * k},
                                     std::pair{std::uint16_t(0x1800 + k), 0x180u + 0x100u * k}}) {
      try {
        sdo.write_u32(n, comm, 1, 0x80000000u | (base + n));
      } catch (const SdoError& e) {
        if (e.abort_code() != kAbortNoObject && e.abort_code() != kAbortNoSubindex) throw;
      }
    }
  }
  const auto hb_ms = static_cast<std::uint32_t>(std::lround(config_.heartbeat_period_s * 1e3));
  sdo.write_u16(n, cia402::kHeartbeatProducer, 0, static_cast<std::uint16_t>(hb_ms));
  const auto consumer_ms = static_cast<std::uint32_t>(
      std::lround(config_.heartbeat_period_s * config_.heartbeat_timeout_periods * 1e3));
  sdo.write_u32(n, cia402::kHeartbeatConsumer, 1,
                std::uint32_t{config_.master_node_id} << 16 | (consumer_ms & 0xFFFF));
  const std::uint32_t mode = sdo.read_u32(n, cia402::kModesDisplay, 0);
  if ((mode & 0xFF) != static_cast<std::uint8_t>(cia402::kModeCsp))
    throw std::runtime_error("node " + std::to_string(n) +
                             " does not report cyclic synchronous position mode (0x6061 = " +
                             std::to_string(mode & 0xFF) + ")");
}

void Cia402Master::configure() {
  for (auto& bus : buses_) bus->open();
  mode_ = Mode::unconfigured;
  fault_.store(0);
  last_fault_.store(0);
  for (auto& j : joints_) {
    j.last_heartbeat_ns = 0;
    j.nmt = NmtState::unknown;
    j.have_position = false;
    j.booted = false;
  }
  can::CanFrame stale;  // what arrived before the reset says nothing about this boot
  for (auto& bus : buses_)
    while (bus->receive(stale)) {
    }
  for (std::size_t b = 0; b < buses_.size(); ++b)
    send(b, nmt_frame(NmtCommand::reset_communication, 0));
  // Boot-up messages (a heartbeat with state 0) from every node.
  const std::int64_t start = clock_.now_ns();
  for (;;) {
    can::CanFrame f;
    const std::int64_t now = clock_.now_ns();
    for (std::size_t b = 0; b < buses_.size(); ++b)
      while (buses_[b]->receive(f)) dispatch(b, f, now);
    bool all = true;
    std::string missing;
    for (int ji = 0; ji < kin::kJoints; ++ji) {
      const Joint& j = joints_[static_cast<std::size_t>(ji)];
      if (!j.booted) {
        all = false;
        missing += " node " + std::to_string(j.node) + " (joint " + std::to_string(ji + 1) +
                   ") on " + buses_[j.bus]->name() + ";";
      }
    }
    if (all) break;
    if (now - start > static_cast<std::int64_t>(config_.boot_timeout_s * 1e9))
      throw std::runtime_error("canopen: no boot-up within " +
                               std::to_string(static_cast<int>(config_.boot_timeout_s * 1e3)) +
                               " ms from" + missing + " check power, wiring, node ids, bitrate");
    clock_.sleep_until(now + 1'000'000);
  }
  for (int ji = 0; ji < kin::kJoints; ++ji) {
    try {
      setup_node(joints_[static_cast<std::size_t>(ji)]);
    } catch (const std::exception& e) {
      throw std::runtime_error("canopen: joint " + std::to_string(ji + 1) + ": " + e.what());
    }
  }
  for (std::size_t b = 0; b < buses_.size(); ++b) send(b, nmt_frame(NmtCommand::start, 0));
  mode_ = Mode::idle;
  next_heartbeat_ns_ = clock_.now_ns();
  const std::int64_t now = clock_.now_ns();
  for (auto& j : joints_) j.last_alive_ns = now;  // the consumer starts with NMT start
  pump_until(&Cia402Master::all_have_position, config_.boot_timeout_s,
             "no position feedback (TPDO) from every drive");
  missed_pdos_.store(0);
}

void Cia402Master::activate() {
  if (mode_ == Mode::unconfigured) throw std::logic_error("canopen: activate() before configure()");
  request_enable();
  pump_until(&Cia402Master::all_enabled, config_.enable_timeout_s + 1.0,
             "drives not in operation enabled");
  drives::DriveFeedback fb;
  (void)read(fb);  // enabling -> running happens in read()
  if (fb.status != DriveStatus::ok) throw std::runtime_error("canopen: " + fault_text());
}

void Cia402Master::deactivate() noexcept {
  if (mode_ == Mode::unconfigured) return;
  // Quick stop until every powered drive stands still (at most 2 s), then a few
  // cycles of "disable voltage", so every drive hears it despite a lost frame:
  // power never goes off while an axis moves.
  drives::DriveFeedback fb;
  const auto period = static_cast<std::int64_t>(config_.sync_period_s * 1e9);
  std::int64_t t = clock_.now_ns();
  const std::int64_t give_up = t + 2'000'000'000;
  mode_ = Mode::stopping;
  int still = 0;
  while (still < 3 && t < give_up) {
    (void)read(fb);
    mode_ = Mode::stopping;  // read() may promote or latch: stay stopping here
    still = all_at_rest() ? still + 1 : 0;
    bus_cycle(clock_.now_ns());
    t += period;
    clock_.sleep_until(t);
  }
  mode_ = Mode::idle;
  for (int i = 0; i < 5; ++i) {
    (void)read(fb);
    bus_cycle(clock_.now_ns());
    t += period;
    clock_.sleep_until(t);
  }
}

std::string Cia402Master::fault_text() const {
  std::uint64_t f = fault_.load(std::memory_order_acquire);
  const bool cleared = f == 0;
  if (cleared) f = last_fault_.load(std::memory_order_acquire);
  const FaultKind k = kind_of(f);
  const int ji = static_cast<int>((f >> 48) & 0xFF) - 1;
  const auto d = static_cast<std::uint32_t>(f);
  if (k == FaultKind::none) return "";
  char who[96] = "";
  if (ji >= 0 && ji < kin::kJoints) {
    const Joint& j = joints_[static_cast<std::size_t>(ji)];
    std::snprintf(who, sizeof who, "joint %d (node %u on %s)", ji + 1, j.node,
                  buses_[j.bus]->name().c_str());
  }
  const auto state = [d] { return cia402::state_name(static_cast<cia402::State>(d)); };
  char b[256];
  switch (k) {
    case FaultKind::emcy:
      std::snprintf(b, sizeof b, "%s: EMCY 0x%04X %s", who, d,
                    cia402::error_code_text(static_cast<std::uint16_t>(d)));
      break;
    case FaultKind::drive_fault:
      std::snprintf(b, sizeof b, "%s: drive in %s (no EMCY received)", who, state());
      break;
    case FaultKind::left_operation:
      std::snprintf(b, sizeof b, "%s: drive left operation enabled (now %s)", who, state());
      break;
    case FaultKind::heartbeat_lost:
      std::snprintf(b, sizeof b, "%s: heartbeat lost (none for %u ms, timeout %.0f ms)", who, d,
                    1e3 * config_.heartbeat_period_s * config_.heartbeat_timeout_periods);
      break;
    case FaultKind::node_reset:
      std::snprintf(b, sizeof b, "%s: node reset or left NMT operational (NMT %s)", who,
                    nmt_state_name(static_cast<NmtState>(d)));
      break;
    case FaultKind::pdo_lost:
      std::snprintf(b, sizeof b, "%s: no PDO for %u bus cycles", who, d);
      break;
    case FaultKind::bus_off:
      std::snprintf(b, sizeof b, "bus %s: bus-off", buses_[d]->name().c_str());
      break;
    case FaultKind::bus_disconnected:
      std::snprintf(b, sizeof b, "bus %s: disconnected", buses_[d]->name().c_str());
      break;
    case FaultKind::enable_timeout:
      std::snprintf(b, sizeof b, "%s: not in operation enabled after %.0f ms (state %s)", who,
                    1e3 * config_.enable_timeout_s, state());
      break;
    case FaultKind::send_failed:
      std::snprintf(b, sizeof b, "bus %s: frames refused for %d cycles in a row",
                    buses_[d]->name().c_str(), config_.pdo_loss_cycles);
      break;
    case FaultKind::bad_setpoint:
      std::snprintf(b, sizeof b, "a non-finite joint set-point was written");
      break;
    case FaultKind::none:
      break;
  }
  return cleared ? std::string(b) + " (cleared by a re-enable)" : std::string(b);
}

MasterStats Cia402Master::stats() const noexcept {
  return {bus_cycles_.load(), missed_pdos_.load(),  late_heartbeats_.load(),
          emcy_.load(),       error_frames_.load(), send_errors_.load()};
}

drives::DriveCounters Cia402Master::drive_counters() const noexcept {
  const MasterStats s = stats();
  drives::DriveCounters c;
  c.bus_cycles = s.bus_cycles;
  c.missed_feedback = s.missed_pdos;
  c.link_errors = s.error_frames + s.send_errors;
  c.late_heartbeats = s.late_heartbeats;
  c.emergencies = s.emcy;
  return c;
}

drives::cia402::State Cia402Master::drive_state(int joint) const noexcept {
  return cia402::decode_state(joints_[static_cast<std::size_t>(joint)].statusword);
}

std::string Cia402Master::describe() const {
  std::string s;
  for (int ji = 0; ji < kin::kJoints; ++ji) {
    const Joint& j = joints_[static_cast<std::size_t>(ji)];
    s += "joint " + std::to_string(ji + 1) + ": node " + std::to_string(j.node) + " on " +
         buses_[j.bus]->name() + " \"" + j.device_name + "\"";
    static constexpr const char* kField[] = {"vendor", "product", "revision", "serial"};
    for (std::uint8_t k = 0; k < j.identity_count; ++k) {
      char v[40];
      std::snprintf(v, sizeof v, k == 3 ? " %s %u" : " %s 0x%08X", kField[k], j.identity[k]);
      s += v;
    }
    if (j.identity_announced == 0xFF)
      s += " (no identity object 0x1018)";
    else if (j.identity_announced == 0)
      s += " (identity object 0x1018 empty)";
    else if (j.identity_count < j.identity_announced)
      s += " (identity object 0x1018 incomplete)";
    s += "\n";
  }
  return s;
}

}  // namespace vvs::canopen
