#include "hw/modbus/modbus_drives.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include <modbus/modbus.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include "common/clock.hpp"
#include "common/rt/rt_loop.hpp"
#include "common/rt/triple_buffer.hpp"

namespace vvs::modbus {

using drives::DriveFeedback;
using drives::DriveStatus;
namespace cia402 = drives::cia402;
using cia402::State;

namespace {

constexpr int kAxes = ModbusDrives::kAxes;
constexpr int kVelocityWindow = 4;  // cycles the velocity is taken over

enum class Phase : std::uint8_t {
  disabled,   // idle controlword (quick stop, or shutdown after deactivate)
  enabling,   // activate(): set-up, fault reset, power state machine
  enabled,    // following write()
  faulted,    // was enabled, an axis faulted or left operation enabled
  disabling,  // deactivate(): hold, disable operation, shutdown
};
enum class Request : std::uint8_t { none, enable, disable, abort };
enum class Cause : std::uint8_t { none, link_lost, left_operation, setup_failed };
enum class SetupStep : std::uint8_t { interpolation_period, modes, modes_display };

// I/O thread -> read().
struct Sample {
  DriveStatus status = DriveStatus::not_active;
  std::array<std::int32_t, kAxes> actual{};
  std::array<double, kAxes> velocity{};  // counts/s
};
// write() -> I/O thread.
struct Command {
  std::uint32_t epoch = 0;  // the activation it belongs to
  std::array<std::int32_t, kAxes> target{};
};

bool is_exception(int e) {
  return e >= EMBXILFUN && e <= EMBXGTAR;  // the gateway answered, refusing
}
bool breaks_connection(int e) {
  return e == ECONNRESET || e == EPIPE || e == EBADF || e == ENOTCONN || e == ECONNREFUSED ||
         e == EIO;
}
bool faulted(State s) {
  return s == State::fault || s == State::fault_reaction_active;
}
std::string hex4(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%04X", v & 0xFFFFu);
  return b;
}
std::string axis_name(int a) {
  return "axis " + std::to_string(a + 1) + " (joint " + std::to_string(a + 1) + ")";
}
std::string registers(int first, int count) {
  return count == 1
             ? "register " + std::to_string(first)
             : "registers " + std::to_string(first) + ".." + std::to_string(first + count - 1);
}
timeval to_timeval(double s) {
  const auto us = static_cast<long>(s * 1e6);
  return {us / 1'000'000, us % 1'000'000};
}

}  // namespace

struct ModbusDrives::Io {
  Io(ModbusConfig c, const std::array<drives::JointScaling, kAxes>& s, const kin::RobotModel& m) {
    user.cfg = std::move(c);
    user.scaling = s;
    user.limits = m.limits;
    validate(user.cfg, kAxes);
    user.ep = parse_modbus_uri(user.cfg.uri);
    user.map = register_map(user.cfg, kAxes);
  }

  // ---- set-up (caller's thread) ----
  void open();
  void check_gateway();
  void start();
  void shutdown() noexcept;  // stops the thread, closes the link
  std::uint32_t post(Request r) noexcept {
    const std::uint32_t id = ++user.posted;
    shared.request.store(id << 8 | static_cast<std::uint32_t>(r), std::memory_order_release);
    return id;
  }
  bool wait_ack(std::uint32_t id, double timeout_s) const noexcept;

  // ---- the I/O thread ----
  void run() noexcept;
  void cycle(std::int64_t now) noexcept;
  void take_request(std::int64_t now) noexcept;
  bool setup() noexcept;  // false: the transaction failed (errno set)
  void build_commands(std::int64_t now) noexcept;
  void on_success(std::int64_t now) noexcept;
  void on_failure(std::int64_t now, int err) noexcept;
  void check_link_lost(std::int64_t now) noexcept;
  void try_reconnect(std::int64_t now) noexcept;
  void link_back() noexcept;
  void take_feedback(std::int64_t now) noexcept;
  void publish() noexcept;
  DriveStatus status_now() const noexcept;
  // RTU has no transaction id: a late answer would be taken for the next one,
  // and flushing while one is arriving cuts it in two. So on RTU, before a
  // request (if anything is waiting) and after a failure, the line is drained
  // until it has been silent for two silent intervals (at least 2 ms, at most
  // the byte timeout), bounded by the response timeout (a babbling line does
  // not stall the cycle).
  // TCP matches transaction ids; there a failure flushes what arrived.
  void before_request() noexcept {
    if (user.ep.transport != Transport::rtu) return;
    int pending = 0;
    const int fd = modbus_get_socket(worker.ctx);
    if (fd >= 0 && ::ioctl(fd, FIONREAD, &pending) == 0 && pending > 0) drain_line(fd);
  }
  void after_failure() noexcept {
    if (worker.ctx == nullptr) return;
    if (user.ep.transport == Transport::rtu) {
      const int fd = modbus_get_socket(worker.ctx);
      if (fd >= 0) drain_line(fd);
    } else {
      modbus_flush(worker.ctx);
    }
  }
  void drain_line(int fd) noexcept {
    const double quiet_s = std::min(user.cfg.byte_timeout_s,
                                    std::max(2e-3, 2 * rtu_silent_interval_s(link_spec(user.cfg))));
    const int quiet_ms = std::max(1, static_cast<int>(std::ceil(quiet_s * 1e3)));
    const std::int64_t end =
        monotonic_ns() + static_cast<std::int64_t>(user.cfg.response_timeout_s * 1e9);
    std::uint8_t junk[256];
    pollfd p{fd, POLLIN, 0};
    while (::poll(&p, 1, quiet_ms) > 0 && monotonic_ns() < end)
      if (::read(fd, junk, sizeof junk) <= 0) break;
  }
  void close_link() noexcept {
    if (worker.ctx != nullptr) modbus_close(worker.ctx);
    worker.connected = false;
  }

  // Set up by the caller's thread (configure(), activate()) and the threads
  // that post requests; the I/O thread only reads what it was started with.
  struct User {
    ModbusConfig cfg;
    ModbusEndpoint ep;
    RegisterMap map;
    std::array<drives::JointScaling, kAxes> scaling;
    std::array<kin::JointLimits, kAxes> limits;
    std::thread thread;
    bool configured = false;
    // As configure() read them (-1: not read, gateway_watchdog_errno says why).
    int gateway_axes = 0, gateway_watchdog_ms = -1, gateway_watchdog_errno = 0;
    std::uint32_t posted = 0;  // request ids
  } user;

  // Between the threads, lock-free.
  struct Shared {
    rt::TripleBuffer<Sample> to_rt;
    rt::TripleBuffer<Command> from_rt;
    std::atomic<bool> stop{false};
    std::atomic<std::uint32_t> epoch{0};
    std::atomic<std::uint32_t> request{0};  // id << 8 | Request
    std::atomic<std::uint32_t> request_ack{0};
    std::atomic<Phase> phase{Phase::disabled};
    std::atomic<DriveStatus> status{DriveStatus::not_active};
    std::atomic<bool> link_up{false};
    std::array<std::atomic<std::uint16_t>, kAxes> statusword{};
    std::array<std::atomic<std::uint16_t>, kAxes> error_code{};
    std::array<std::atomic<std::int16_t>, kAxes> mode_display{};
    std::atomic<Cause> cause{Cause::none};
    std::atomic<int> cause_axis{-1};
    std::atomic<std::uint16_t> cause_statusword{0};
    std::atomic<SetupStep> setup_step{SetupStep::modes};
    std::atomic<int> setup_errno{0};
    std::atomic<int> last_errno{0};
    // Every failure since the last good transaction was an exception answer:
    // the gateway is there and refuses (fault_text() says so).
    std::atomic<bool> only_refusals{true};
    std::atomic<std::uint64_t> cycles{0}, failures{0}, overruns{0}, reconnects{0};
  } shared;

  // The I/O thread's own (the link is opened by configure() before the thread
  // starts and closed after it stops).
  struct Worker {
    modbus_t* ctx = nullptr;
    bool connected = false;
    std::int64_t last_ok_ns = 0;
    std::int64_t next_reconnect_ns = 0;
    std::uint32_t last_request_id = 0;
    std::array<AxisFeedback, kAxes> fb{};
    std::array<AxisCommand, kAxes> cmd{};
    std::array<std::int32_t, kAxes> hold{};  // target while not following write()
    std::uint16_t idle_cw = cia402::kCmdQuickStop;
    Command latest{};
    bool following = false;  // a write() of this activation arrived
    bool setup_written = false;
    bool mode_confirmed = false;
    int disable_stage = 0;
    std::int64_t stage_start_ns = 0;
    std::array<std::uint16_t, 128> cmd_regs{};
    std::array<std::uint16_t, 128> fb_regs{};
    // Positions of the last cycles, for the velocity.
    std::array<std::array<std::int32_t, kAxes>, kVelocityWindow + 1> hist_pos{};
    std::array<std::int64_t, kVelocityWindow + 1> hist_t{};
    int hist_n = 0, hist_i = 0;
    std::array<double, kAxes> velocity{};
  } worker;

  void note_error(int err) noexcept {
    shared.last_errno.store(err, std::memory_order_relaxed);
    if (!is_exception(err)) shared.only_refusals.store(false, std::memory_order_relaxed);
  }
};

// ---------------------------------------------------------------- set-up

void ModbusDrives::Io::open() {
  if (user.ep.transport == Transport::tcp) {
    worker.ctx = modbus_new_tcp_pi(user.ep.host.c_str(), std::to_string(user.ep.port).c_str());
  } else {
    const char parity = user.cfg.parity == Parity::none   ? 'N'
                        : user.cfg.parity == Parity::even ? 'E'
                                                          : 'O';
    worker.ctx = modbus_new_rtu(user.ep.device.c_str(), user.cfg.baud, parity, user.cfg.data_bits,
                                user.cfg.stop_bits);
  }
  if (worker.ctx == nullptr)
    throw std::runtime_error("ModbusDrives::configure: " + user.cfg.uri + ": " +
                             modbus_strerror(errno));
  const timeval rt = to_timeval(user.cfg.response_timeout_s),
                bt = to_timeval(user.cfg.byte_timeout_s);
  if (modbus_set_slave(worker.ctx, user.cfg.slave_id) != 0 ||
      modbus_set_response_timeout(worker.ctx, static_cast<std::uint32_t>(rt.tv_sec),
                                  static_cast<std::uint32_t>(rt.tv_usec)) != 0 ||
      modbus_set_byte_timeout(worker.ctx, static_cast<std::uint32_t>(bt.tv_sec),
                              static_cast<std::uint32_t>(bt.tv_usec)) != 0 ||
      modbus_set_error_recovery(worker.ctx, MODBUS_ERROR_RECOVERY_NONE) != 0)
    throw std::runtime_error("ModbusDrives::configure: " + user.cfg.uri +
                             ": setting the slave id and timeouts: " + modbus_strerror(errno));
  if (modbus_connect(worker.ctx) != 0)
    throw std::runtime_error("ModbusDrives::configure: cannot connect to " + user.cfg.uri + ": " +
                             modbus_strerror(errno));
  worker.connected = true;
}

void ModbusDrives::Io::check_gateway() {
  const std::string at = " from the gateway at " + user.cfg.uri + " failed: ";
  auto read = [&](int first, int count, std::uint16_t* dest, const std::string& what) {
    if (modbus_read_registers(worker.ctx, first, count, dest) != count)
      throw std::runtime_error("ModbusDrives::configure: " + what + ": reading " +
                               registers(first, count) + at + modbus_strerror(errno));
  };
  std::uint16_t regs[8];
  for (int a = 0; a < kAxes; ++a) {
    const std::string who = axis_name(a) + " does not answer";
    read(user.map.command_base(a), reg::kCommandStride, regs,
         who + " (command block: controlword, target position)");
    read(user.map.feedback_base(a), reg::kFeedbackStride, regs,
         who + " (feedback block: statusword, actual position, error code)");
    read(user.map.mode_address(a), 1, regs, who + " (modes of operation)");
    read(user.map.mode_display_address(a), 1, regs, who + " (modes of operation display)");
  }
  read(user.map.address(reg::kAxisCount), 1, regs, "the gateway's axis count");
  if (regs[0] < kAxes)
    throw std::runtime_error("ModbusDrives::configure: the gateway at " + user.cfg.uri +
                             " serves " + std::to_string(regs[0]) + " axes (register " +
                             std::to_string(user.map.address(reg::kAxisCount)) + "), " +
                             std::to_string(kAxes) + " are needed");
  user.gateway_axes = regs[0];
  // The gateway's watchdog, where it says (informative: not every gateway has it).
  if (modbus_read_registers(worker.ctx, user.map.address(reg::kWatchdogMs), 1, regs) == 1) {
    user.gateway_watchdog_ms = regs[0];
  } else {
    user.gateway_watchdog_errno = errno;
    after_failure();  // a late answer must not be taken for the next request's
  }
  read(user.map.feedback_start(), user.map.feedback_count(), worker.fb_regs.data(),
       "the feedback area");
  decode_feedback(worker.fb_regs, user.map.word_order, worker.fb);
  // The cycle's own transaction once, holding every axis where it is.
  for (int a = 0; a < kAxes; ++a) worker.cmd[a] = {worker.idle_cw, worker.fb[a].actual};
  encode_commands(worker.cmd, user.map.word_order, worker.cmd_regs);
  if (modbus_write_and_read_registers(worker.ctx, user.map.command_start(),
                                      user.map.command_count(), worker.cmd_regs.data(),
                                      user.map.feedback_start(), user.map.feedback_count(),
                                      worker.fb_regs.data()) != user.map.feedback_count())
    throw std::runtime_error(
        "ModbusDrives::configure: the gateway does not take the cycle's FC23 (write " +
        registers(user.map.command_start(), user.map.command_count()) + ", read " +
        registers(user.map.feedback_start(), user.map.feedback_count()) + ")" + at +
        modbus_strerror(errno));
}

void ModbusDrives::Io::start() {
  const std::int64_t now = monotonic_ns();
  take_feedback(now);
  for (int a = 0; a < kAxes; ++a) worker.hold[a] = worker.fb[a].actual;
  worker.last_ok_ns = now;
  shared.link_up = true;
  shared.phase = Phase::disabled;
  shared.cause = Cause::none;
  worker.last_request_id = shared.request.load() >> 8;
  publish();
  shared.stop = false;
  user.thread = std::thread([this] { run(); });
}

void ModbusDrives::Io::shutdown() noexcept {
  shared.stop = true;
  if (user.thread.joinable()) user.thread.join();
  if (worker.ctx != nullptr) {
    modbus_close(worker.ctx);
    modbus_free(worker.ctx);
    worker.ctx = nullptr;
  }
  worker.connected = false;
  shared.link_up = false;
  user.configured = false;
  shared.phase = Phase::disabled;
  shared.status.store(DriveStatus::not_active);
}

bool ModbusDrives::Io::wait_ack(std::uint32_t id, double timeout_s) const noexcept {
  const std::int64_t end = monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  while (shared.request_ack.load(std::memory_order_acquire) != id) {
    if (monotonic_ns() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

// ---------------------------------------------------------------- I/O thread

void ModbusDrives::Io::run() noexcept {
  vvs::MonotonicClock clock;
  rt::LoopStats stats;
  const auto period_ns = static_cast<std::int64_t>(user.cfg.cycle_s * 1e9);
  rt::run_loop(clock, period_ns, shared.stop, stats, [&](std::int64_t) noexcept {
    cycle(clock.now_ns());
    shared.overruns.store(stats.overruns, std::memory_order_relaxed);
  });
}

void ModbusDrives::Io::take_request(std::int64_t now) noexcept {
  const std::uint32_t r = shared.request.load(std::memory_order_acquire);
  if (r >> 8 == worker.last_request_id) return;
  worker.last_request_id = r >> 8;
  switch (static_cast<Request>(r & 0xFF)) {
    case Request::enable:
      if (shared.link_up) {
        shared.phase = Phase::enabling;
        worker.setup_written = worker.mode_confirmed = false;
      }
      break;
    case Request::disable:
      if (shared.phase != Phase::disabled) {
        // Hold where each axis is going (its last target), then power down.
        for (int a = 0; a < kAxes; ++a) worker.hold[a] = worker.cmd[a].target;
        shared.phase = Phase::disabling;
        worker.disable_stage = 0;
        worker.stage_start_ns = now;
      }
      break;
    case Request::abort:
      shared.phase = Phase::disabled;
      worker.idle_cw = cia402::kCmdQuickStop;
      break;
    case Request::none:
      break;
  }
  shared.request_ack.store(worker.last_request_id, std::memory_order_release);
}

void ModbusDrives::Io::cycle(std::int64_t now) noexcept {
  take_request(now);
  if (!worker.connected) {
    if (now >= worker.next_reconnect_ns) try_reconnect(now);
    if (!worker.connected) {
      check_link_lost(now);
      publish();
      return;
    }
  }
  if (shared.phase == Phase::enabling && !worker.mode_confirmed && !setup()) {
    const int err = errno;
    if (is_exception(err)) {
      // The gateway refuses the set-up (a CSP-only gateway without mode
      // registers, say): activate() reports it; the link itself is fine.
      shared.setup_errno = err;
      shared.cause = Cause::setup_failed;
      shared.phase = Phase::disabled;
      worker.last_ok_ns = now;
    } else {
      on_failure(now, err);
    }
    publish();
    return;
  }
  // The commands go out on the feedback of the previous cycle: one cycle late,
  // as on any cyclic fieldbus.
  build_commands(now);
  encode_commands(worker.cmd, user.map.word_order, worker.cmd_regs);
  before_request();
  const int rc = modbus_write_and_read_registers(
      worker.ctx, user.map.command_start(), user.map.command_count(), worker.cmd_regs.data(),
      user.map.feedback_start(), user.map.feedback_count(), worker.fb_regs.data());
  if (rc == user.map.feedback_count())
    on_success(now);
  else
    on_failure(now, rc < 0 ? errno : EMBBADDATA);
  publish();
}

bool ModbusDrives::Io::setup() noexcept {
  if (!worker.setup_written) {
    std::uint16_t period[2];
    encode_interpolation_period(user.cfg.cycle_s, period);
    shared.setup_step = SetupStep::interpolation_period;
    before_request();
    if (modbus_write_registers(worker.ctx, user.map.address(reg::kInterpolationPeriodValue), 2,
                               period) != 2)
      return false;
    std::uint16_t modes[kAxes];
    for (auto& m : modes) m = static_cast<std::uint16_t>(cia402::kModeCsp);
    shared.setup_step = SetupStep::modes;
    before_request();
    if (modbus_write_registers(worker.ctx, user.map.mode_address(0), kAxes, modes) != kAxes)
      return false;
    worker.setup_written = true;
  }
  std::uint16_t shown[kAxes];
  shared.setup_step = SetupStep::modes_display;
  before_request();
  if (modbus_read_registers(worker.ctx, user.map.mode_display_address(0), kAxes, shown) != kAxes)
    return false;
  bool all = true;
  for (int a = 0; a < kAxes; ++a) {
    shared.mode_display[a].store(static_cast<std::int16_t>(shown[a]), std::memory_order_relaxed);
    all = all && static_cast<std::int8_t>(shown[a] & 0xFF) == cia402::kModeCsp;
  }
  worker.mode_confirmed = all;
  return true;
}

void ModbusDrives::Io::build_commands(std::int64_t now) noexcept {
  if (shared.from_rt.update()) {
    worker.latest = shared.from_rt.front();
  }
  const bool fresh = worker.latest.epoch == shared.epoch.load(std::memory_order_relaxed) &&
                     worker.latest.epoch != 0;
  const Phase p = shared.phase;
  for (int a = 0; a < kAxes; ++a) {
    const State s = cia402::decode_state(worker.fb[a].statusword);
    std::uint16_t cw = worker.idle_cw;
    std::int32_t target = worker.fb[a].actual;
    switch (p) {
      case Phase::disabled:
        break;
      case Phase::enabling:
        if (s == State::fault)
          cw = (worker.cmd[a].controlword & cia402::kCmdFaultReset) ? cia402::kCmdDisableVoltage
                                                                    : cia402::kCmdFaultReset;
        else if (s == State::fault_reaction_active)
          cw = cia402::kCmdDisableVoltage;
        else if (s == State::switched_on && !worker.mode_confirmed)
          cw = cia402::kCmdSwitchOn;  // enable only in CSP
        else
          cw = cia402::next_command_towards_enabled(s);
        break;
      case Phase::enabled:
        cw = cia402::kCmdEnableOperation;
        target = fresh ? worker.latest.target[a] : worker.hold[a];
        break;
      case Phase::faulted:
        // The axes still enabled hold the last target; the others are down.
        cw = cia402::kCmdEnableOperation;
        target = worker.hold[a];
        break;
      case Phase::disabling:
        target = worker.hold[a];
        cw = worker.disable_stage == 0   ? cia402::kCmdEnableOperation
             : worker.disable_stage == 1 ? cia402::kCmdSwitchOn  // disable operation
                                         : cia402::kCmdShutdown;
        break;
    }
    worker.cmd[a] = {cw, target};
  }
  (void)now;
}

void ModbusDrives::Io::take_feedback(std::int64_t now) noexcept {
  decode_feedback(
      std::span(worker.fb_regs).first(static_cast<std::size_t>(user.map.feedback_count())),
      user.map.word_order, worker.fb);
  for (int a = 0; a < kAxes; ++a) {
    shared.statusword[a].store(worker.fb[a].statusword, std::memory_order_relaxed);
    shared.error_code[a].store(worker.fb[a].error_code, std::memory_order_relaxed);
  }
  // Velocity over the last kVelocityWindow cycles (one cycle alone is too
  // jittery: the gateway samples at its own times).
  worker.hist_i = (worker.hist_i + 1) % (kVelocityWindow + 1);
  for (int a = 0; a < kAxes; ++a) worker.hist_pos[worker.hist_i][a] = worker.fb[a].actual;
  worker.hist_t[worker.hist_i] = now;
  worker.hist_n = std::min(worker.hist_n + 1, kVelocityWindow + 1);
  const int oldest = (worker.hist_i + kVelocityWindow + 2 - worker.hist_n) % (kVelocityWindow + 1);
  const double dt = static_cast<double>(now - worker.hist_t[oldest]) * 1e-9;
  for (int a = 0; a < kAxes; ++a)
    worker.velocity[a] = worker.hist_n > 1 && dt > 0
                             ? static_cast<double>(std::int64_t{worker.hist_pos[worker.hist_i][a]} -
                                                   worker.hist_pos[oldest][a]) /
                                   dt
                             : 0.0;
}

void ModbusDrives::Io::on_success(std::int64_t now) noexcept {
  shared.cycles.fetch_add(1, std::memory_order_relaxed);
  worker.last_ok_ns = now;
  shared.only_refusals.store(true, std::memory_order_relaxed);
  if (!shared.link_up) link_back();
  take_feedback(now);
  if (worker.hist_n == 1)
    for (int a = 0; a < kAxes; ++a) worker.hold[a] = worker.fb[a].actual;

  bool all_enabled = true, all_below_enabled = true, all_ready = true;
  int first_off = -1, first_fault = -1;
  for (int a = 0; a < kAxes; ++a) {
    const State s = cia402::decode_state(worker.fb[a].statusword);
    if (s != State::operation_enabled) {
      all_enabled = false;
      if (first_off < 0) first_off = a;
      if (first_fault < 0 && faulted(s)) first_fault = a;
    } else {
      all_below_enabled = false;
    }
    if (s == State::switched_on || s == State::operation_enabled) all_ready = false;
  }
  const int culprit = first_fault >= 0 ? first_fault : first_off;
  switch (shared.phase.load()) {
    case Phase::enabling:
      if (all_enabled && worker.mode_confirmed) {
        for (int a = 0; a < kAxes; ++a) worker.hold[a] = worker.fb[a].actual;
        shared.epoch.fetch_add(1, std::memory_order_acq_rel);
        shared.cause = Cause::none;
        shared.phase = Phase::enabled;
      }
      break;
    case Phase::enabled:
      if (!all_enabled) {
        for (int a = 0; a < kAxes; ++a) worker.hold[a] = worker.cmd[a].target;
        shared.cause_axis = culprit;
        shared.cause_statusword = worker.fb[culprit].statusword;
        shared.cause = Cause::left_operation;
        shared.phase = Phase::faulted;
      }
      break;
    case Phase::disabling: {
      // Each stage ends when the axes got there, or after half a second.
      const bool timed_out = now - worker.stage_start_ns > 500'000'000;
      bool at_rest = true;
      for (int a = 0; a < kAxes; ++a) at_rest = at_rest && std::abs(worker.velocity[a]) < 1.0;
      const bool done = worker.disable_stage == 0   ? at_rest && worker.hist_n > kVelocityWindow
                        : worker.disable_stage == 1 ? all_below_enabled
                                                    : all_ready;
      if (done || timed_out) {
        worker.stage_start_ns = now;
        if (++worker.disable_stage > 2) {
          worker.idle_cw = cia402::kCmdShutdown;
          shared.phase = Phase::disabled;
        }
      }
      break;
    }
    default:
      break;
  }
}

void ModbusDrives::Io::on_failure(std::int64_t now, int err) noexcept {
  note_error(err);
  shared.failures.fetch_add(1, std::memory_order_relaxed);
  if (breaks_connection(err)) {
    close_link();
    worker.next_reconnect_ns = now;
  } else {
    after_failure();  // a late answer must not be taken for the next one
  }
  check_link_lost(now);
}

void ModbusDrives::Io::check_link_lost(std::int64_t now) noexcept {
  if (!shared.link_up ||
      now - worker.last_ok_ns <= static_cast<std::int64_t>(user.cfg.link_lost_s * 1e9))
    return;
  shared.link_up = false;
  shared.cause = Cause::link_lost;
  // Nothing is commanded any more: after the link is back the axes stay down
  // until activate() (the gateway's watchdog has stopped them meanwhile).
  shared.phase = Phase::disabled;
  worker.idle_cw = cia402::kCmdQuickStop;
  if (user.ep.transport == Transport::tcp) {
    close_link();  // start afresh: no stale answers, and a restarted gateway is found
    worker.next_reconnect_ns = now;
  }
  // A serial line has no connection to renew: the cycle goes on asking (a port
  // that fails itself, an unplugged adapter, is reopened as a broken connection).
  spdlog::warn("modbus: link to {} lost ({}); {}", user.cfg.uri,
               modbus_strerror(shared.last_errno.load()),
               user.ep.transport == Transport::tcp ? "reconnecting" : "still asking every cycle");
}

void ModbusDrives::Io::link_back() noexcept {
  shared.link_up = true;
  worker.hist_n = 0;  // no velocity across the gap; hold is taken from the first feedback
  shared.reconnects.fetch_add(1, std::memory_order_relaxed);
  spdlog::info("modbus: link to {} is back; the axes stay disabled until activate()", user.cfg.uri);
}

void ModbusDrives::Io::try_reconnect(std::int64_t now) noexcept {
  worker.next_reconnect_ns = now + static_cast<std::int64_t>(user.cfg.reconnect_s * 1e9);
  if (modbus_connect(worker.ctx) != 0) {
    note_error(errno);
    return;
  }
  // The link counts as back only once the gateway answers.
  before_request();
  if (modbus_read_registers(worker.ctx, user.map.feedback_start(), user.map.feedback_count(),
                            worker.fb_regs.data()) != user.map.feedback_count()) {
    note_error(errno);
    modbus_close(worker.ctx);
    return;
  }
  worker.connected = true;
  worker.hist_n = 0;
  if (!shared.link_up) link_back();
  take_feedback(now);
  for (int a = 0; a < kAxes; ++a) worker.hold[a] = worker.fb[a].actual;
  worker.last_ok_ns = now;
}

DriveStatus ModbusDrives::Io::status_now() const noexcept {
  if (!shared.link_up) return DriveStatus::bus_lost;
  for (int a = 0; a < kAxes; ++a)
    if (faulted(cia402::decode_state(worker.fb[a].statusword))) return DriveStatus::fault;
  switch (shared.phase.load()) {
    case Phase::enabled:
      return DriveStatus::ok;
    case Phase::faulted:
      return DriveStatus::fault;
    default:
      return DriveStatus::not_active;
  }
}

void ModbusDrives::Io::publish() noexcept {
  Sample& s = shared.to_rt.back();
  s.status = status_now();
  for (int a = 0; a < kAxes; ++a) {
    s.actual[a] = worker.fb[a].actual;
    s.velocity[a] = shared.link_up ? worker.velocity[a] : 0.0;
  }
  shared.to_rt.publish();
  shared.status.store(s.status, std::memory_order_release);
}

// ---------------------------------------------------------------- the interface

ModbusDrives::ModbusDrives(ModbusConfig config,
                           const std::array<drives::JointScaling, kAxes>& scaling,
                           const kin::RobotModel& model)
    : io_(std::make_unique<Io>(std::move(config), scaling, model)) {}

ModbusDrives::~ModbusDrives() {
  deactivate();
  io_->shutdown();
}

void ModbusDrives::configure() {
  Io& io = *io_;
  if (io.user.configured) {
    deactivate();
    io.shutdown();
  }
  for (int j = 0; j < kAxes; ++j)
    io.user.scaling[j].validate_range(io.user.limits[j].min_rad, io.user.limits[j].max_rad,
                                      ("ModbusDrives: joint " + std::to_string(j + 1)).c_str());
  try {
    io.open();
    io.check_gateway();
  } catch (...) {
    io.shutdown();
    throw;
  }
  io.start();
  io.user.configured = true;
}

drives::DriveCounters ModbusDrives::drive_counters() const noexcept {
  const Counters c = counters();
  drives::DriveCounters d;
  d.bus_cycles = c.cycles;
  d.missed_feedback = c.overruns;  // a cycle whose answer came late
  d.link_errors = c.failed_transactions;
  d.reconnects = c.reconnects;
  return d;
}

void ModbusDrives::request_enable() noexcept {
  Io& io = *io_;
  const Phase p = io.shared.phase;
  if (!io.user.configured || !io.shared.link_up || p == Phase::enabled || p == Phase::enabling)
    return;
  io.post(Request::enable);
}

void ModbusDrives::activate() {
  Io& io = *io_;
  if (!io.user.configured) throw std::logic_error("ModbusDrives::activate: configure() first");
  const std::string where = "ModbusDrives::activate (" + io.user.cfg.uri + "): ";
  if (!io.shared.link_up)
    throw std::runtime_error(where + "the link is lost (" + modbus_strerror(io.shared.last_errno) +
                             ")");
  const std::uint32_t id = io.post(Request::enable);
  if (!io.wait_ack(id, io.user.cfg.activate_timeout_s + 1.0))
    throw std::runtime_error(where + "the I/O thread does not run");
  const std::int64_t end =
      monotonic_ns() + static_cast<std::int64_t>(io.user.cfg.activate_timeout_s * 1e9);
  while (monotonic_ns() < end) {
    const Phase p = io.shared.phase;
    if (p == Phase::enabled) return;
    if (p != Phase::enabling) {
      if (io.shared.cause == Cause::setup_failed) {
        const SetupStep step = io.shared.setup_step;
        const std::string what =
            step == SetupStep::interpolation_period
                ? "writing the interpolation period (" +
                      registers(io.user.map.address(reg::kInterpolationPeriodValue), 2) + ")"
            : step == SetupStep::modes
                ? "writing CSP into the modes of operation (" +
                      registers(io.user.map.mode_address(0), kAxes) + ")"
                : "reading the modes of operation display (" +
                      registers(io.user.map.mode_display_address(0), kAxes) + ")";
        throw std::runtime_error(where + what + ": " + modbus_strerror(io.shared.setup_errno));
      }
      throw std::runtime_error(where + "interrupted: " + fault_text());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // Stuck: name the first axis that is not there, and leave nothing half-enabled.
  io.post(Request::abort);
  std::string why;
  for (int a = 0; a < kAxes && why.empty(); ++a) {
    const std::uint16_t sw = io.shared.statusword[a];
    const State s = cia402::decode_state(sw);
    const auto mode = static_cast<std::int8_t>(io.shared.mode_display[a].load() & 0xFF);
    if (mode != cia402::kModeCsp)
      why = axis_name(a) + " does not show CSP mode (modes of operation display " +
            std::to_string(mode) + ", expected " + std::to_string(cia402::kModeCsp) + ")";
    else if (s != State::operation_enabled) {
      why = axis_name(a) + " is stuck in '" + cia402::state_name(s) + "' (statusword " + hex4(sw) +
            ")";
      if (faulted(s)) {
        const std::uint16_t code = io.shared.error_code[a];
        why += ", error " + hex4(code) + " " + cia402::error_code_text(code);
      }
    }
  }
  if (why.empty()) why = "the axes did not settle (" + fault_text() + ")";
  throw std::runtime_error(where + "not every axis reached operation enabled within " +
                           std::to_string(static_cast<int>(io.user.cfg.activate_timeout_s * 1e3)) +
                           " ms: " + why);
}

DriveStatus ModbusDrives::read(DriveFeedback& out) noexcept {
  Io& io = *io_;
  io.shared.to_rt.update();
  const Sample& s = io.shared.to_rt.front();
  out.status = s.status;
  for (int a = 0; a < kAxes; ++a) {
    out.position_rad[a] = io.user.scaling[a].to_rad(s.actual[a]);
    out.velocity_rad_s[a] = s.velocity[a] / io.user.scaling[a].counts_per_rad();
  }
  return out.status;
}

DriveStatus ModbusDrives::write(const kin::Joints& position_rad) noexcept {
  Io& io = *io_;
  const DriveStatus st = io.shared.status.load(std::memory_order_acquire);
  if (io.shared.phase.load(std::memory_order_relaxed) != Phase::enabled || st != DriveStatus::ok)
    return st == DriveStatus::ok ? DriveStatus::not_active : st;
  if (!position_rad.allFinite()) return DriveStatus::fault;  // refused: nothing is sent
  Command& c = io.shared.from_rt.back();
  c.epoch = io.shared.epoch.load(std::memory_order_acquire);
  for (int a = 0; a < kAxes; ++a) c.target[a] = io.user.scaling[a].to_counts(position_rad[a]);
  io.shared.from_rt.publish();
  return DriveStatus::ok;
}

void ModbusDrives::deactivate() noexcept {
  Io& io = *io_;
  if (!io.user.configured || io.shared.phase == Phase::disabled) return;
  const std::uint32_t id = io.post(Request::disable);
  if (!io.wait_ack(id, 1.0)) return;
  const std::int64_t end = monotonic_ns() + 2'000'000'000;  // three stages of at most 0.5 s
  while (io.shared.phase == Phase::disabling && monotonic_ns() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

std::string ModbusDrives::describe() const {
  const Io& io = *io_;
  if (!io.user.configured) return {};
  return "gateway at " + io.user.cfg.uri + ": " + std::to_string(io.user.gateway_axes) +
         " axes served, " +
         (io.user.gateway_watchdog_ms >= 0
              ? "command watchdog " + std::to_string(io.user.gateway_watchdog_ms) + " ms"
          : io.user.gateway_watchdog_errno == EMBXILADD
              ? "no command watchdog register"
              : "command watchdog not read (" +
                    std::string(modbus_strerror(io.user.gateway_watchdog_errno)) + ")") +
         "\n";
}

std::string ModbusDrives::fault_text() const {
  const Io& io = *io_;
  const int err = io.shared.last_errno;
  const std::string lost_ms = std::to_string(static_cast<int>(io.user.cfg.link_lost_s * 1e3));
  // A gateway that answers with exceptions is there, but no cycle gets through.
  if (io.user.configured && !io.shared.link_up && io.shared.only_refusals && is_exception(err))
    return "Modbus link to " + io.user.cfg.uri +
           " lost: the gateway refused every transaction for " + "more than " + lost_ms +
           " ms (exception " + std::to_string(err - MODBUS_ENOBASE) + ": " + modbus_strerror(err) +
           ")";
  if (io.user.configured && !io.shared.link_up)
    return "Modbus link to " + io.user.cfg.uri + " lost: no answer for more than " + lost_ms +
           " ms (last error: " + modbus_strerror(err) + ")";
  std::string text;
  for (int a = 0; a < kAxes; ++a) {
    const std::uint16_t sw = io.shared.statusword[a];
    const State s = cia402::decode_state(sw);
    if (!faulted(s)) continue;
    const std::uint16_t code = io.shared.error_code[a];
    if (!text.empty()) text += "; ";
    text += axis_name(a) + ": fault " + hex4(code) + " " + cia402::error_code_text(code);
    if (s == State::fault_reaction_active) text += " (fault reaction active)";
  }
  if (!text.empty()) return text;
  switch (io.shared.cause.load()) {
    case Cause::link_lost:
      return "Modbus link to " + io.user.cfg.uri + " was lost (" +
             modbus_strerror(io.shared.last_errno) + "); activate() to enable the axes again";
    case Cause::left_operation: {
      const int a = io.shared.cause_axis;
      const std::uint16_t sw = io.shared.cause_statusword;
      return axis_name(a) + " left operation enabled: '" +
             cia402::state_name(cia402::decode_state(sw)) + "' (statusword " + hex4(sw) + ")";
    }
    case Cause::setup_failed:
      return "the gateway refused the set-up: " +
             std::string(modbus_strerror(io.shared.setup_errno));
    case Cause::none:
      break;
  }
  return "";
}

std::array<cia402::State, ModbusDrives::kAxes> ModbusDrives::axis_states() const noexcept {
  std::array<cia402::State, kAxes> s{};
  for (int a = 0; a < kAxes; ++a) s[a] = cia402::decode_state(io_->shared.statusword[a]);
  return s;
}

ModbusDrives::Counters ModbusDrives::counters() const noexcept {
  return {io_->shared.cycles.load(), io_->shared.failures.load(), io_->shared.overruns.load(),
          io_->shared.reconnects.load()};
}

}  // namespace vvs::modbus
