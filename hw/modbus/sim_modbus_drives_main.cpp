// sim-modbus-drives: a simulated multi-axis Modbus drive gateway (7 CiA 402
// axes in CSP by default) on libmodbus's server API, with the register map of
// hw/modbus/register_map.hpp (docs/protocol.md, "Modbus register map").
//   TCP: sim-modbus-drives [--address 127.0.0.1] [--port 1502]   (0: the kernel
//        picks; prints "sim-modbus-drives: listening on HOST:PORT" when ready)
//   RTU: sim-modbus-drives --rtu /dev/pts/N [--baud 115200 --parity even
//        --stop-bits 1 --slave-id 1]   (prints "... serving RTU on DEVICE ...")
// One hw::drives::SimAxis per axis, stepped in real time (CLOCK_MONOTONIC);
// the controlwords, targets, modes and interpolation period the master writes
// drive them; statuswords, actual positions and error codes are served.
// Watchdog: when no command write arrives for --watchdog-ms, every powered
// axis gets a quick stop (the safe stop on a lost link). Fault injection:
// --fault-axis N --fault-code 0x7305 --fault-after-ms T (after the axis has
// been in operation enabled that long, once), and SIGUSR1 raises that fault at
// once (--fault-persistent: and again after every reset). One TCP client at a time; a new one is
// accepted after a disconnect (or when the current one has been silent for longer than the
// watchdog). SIGTERM / SIGINT stop it cleanly. Single-threaded poll loop; not real-time.
#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <arpa/inet.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "common/clock.hpp"
#include "common/process.hpp"
#include "hw/drives/cia402.hpp"
#include "hw/drives/sim_axis.hpp"
#include "hw/modbus/register_map.hpp"

namespace {

namespace mb = vvs::modbus;
namespace reg = vvs::modbus::reg;
namespace cia402 = vvs::drives::cia402;
using cia402::State;

std::atomic<bool> g_fault_now{false};
extern "C" void on_usr1(int) {
  g_fault_now.store(true, std::memory_order_relaxed);
}

void say(const std::string& line) {
  std::printf("sim-modbus-drives: %s\n", line.c_str());
  std::fflush(stdout);
}

// Reads and drops until the line has been silent for 5 ms (at most 200 ms).
void drain_line(int fd) {
  const std::int64_t end = vvs::monotonic_ns() + 200'000'000;
  std::uint8_t junk[256];
  pollfd p{fd, POLLIN, 0};
  while (::poll(&p, 1, 5) > 0 && vvs::monotonic_ns() < end)
    if (::read(fd, junk, sizeof junk) <= 0) break;
}

std::uint16_t be16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] << 8 | p[1]);
}

struct Options {
  int axes = 7;
  std::uint16_t address_offset = 0;
  mb::WordOrder word_order = mb::WordOrder::high_first;
  double watchdog_s = 0.1;
  int fault_axis = 0;  // 1-based; 0: none
  std::uint16_t fault_code = 0xFF00;
  double fault_after_s = -1;      // < 0: only on SIGUSR1
  bool fault_persistent = false;  // a reset does not clear it (a broken encoder)
};

class Gateway {
 public:
  Gateway(const Options& o, const std::vector<vvs::drives::SimAxis>& axes, modbus_mapping_t* m)
      : o_(o), map_{o.address_offset, o.word_order, o.axes}, axes_(axes), m_(m) {
    enabled_s_.assign(axes_.size(), 0.0);
    regs(reg::kAxisCount) = static_cast<std::uint16_t>(o.axes);
    regs(reg::kWatchdogMs) = static_cast<std::uint16_t>(std::lround(o.watchdog_s * 1e3));
    std::uint16_t period[2];
    mb::encode_interpolation_period(0.002, period);
    regs(reg::kInterpolationPeriodValue) = period[0];
    regs(reg::kInterpolationPeriodExponent) = period[1];
    refresh();
  }

  // Real time up to `now`: the axes, the watchdog, the injected fault.
  void advance(std::int64_t now) {
    if (last_step_ns_ == 0) last_step_ns_ = last_command_ns_ = now;
    // After a stall (SIGSTOP) at most one second is caught up.
    double dt = std::min(1.0, static_cast<double>(now - last_step_ns_) * 1e-9);
    last_step_ns_ = now;
    while (dt > 0) {
      const double h = std::min(dt, 0.0005);
      for (std::size_t a = 0; a < axes_.size(); ++a) {
        axes_[a].step(h);
        if (axes_[a].state() == State::operation_enabled) enabled_s_[a] += h;
      }
      dt -= h;
    }
    if (o_.watchdog_s > 0 &&
        now - last_command_ns_ > static_cast<std::int64_t>(o_.watchdog_s * 1e9)) {
      std::string stopped;
      for (std::size_t a = 0; a < axes_.size(); ++a) {
        const State s = axes_[a].state();
        if (s == State::operation_enabled || s == State::switched_on ||
            s == State::ready_to_switch_on) {
          axes_[a].set_controlword(cia402::kCmdQuickStop);
          stopped += " " + std::to_string(a + 1);
        }
      }
      if (!stopped.empty()) {
        ++watchdog_stops_;
        say("watchdog: no command for " + std::to_string(std::lround(o_.watchdog_s * 1e3)) +
            " ms: quick stop of axes" + stopped);
      }
    }
    if (o_.fault_axis > 0) {
      auto& ax = axes_[static_cast<std::size_t>(o_.fault_axis - 1)];
      const bool timed =
          o_.fault_after_s >= 0 && !fault_done_ &&
          enabled_s_[static_cast<std::size_t>(o_.fault_axis - 1)] >= o_.fault_after_s;
      if (timed || g_fault_now.exchange(false)) {
        fault_done_ = fault_done_ || timed;
        ax.inject_fault(o_.fault_code);
        char code[8];
        std::snprintf(code, sizeof code, "0x%04X", o_.fault_code);
        say("axis " + std::to_string(o_.fault_axis) + ": fault " + code + " (" +
            cia402::error_code_text(o_.fault_code) + ") injected");
      }
    }
    keep_persistent_fault();
  }

  // Checks a request and applies what it writes to the axes. Returns 0 if it
  // may be answered, else the Modbus exception code to answer with.
  int apply(const std::uint8_t* req, int len, int header, std::int64_t now) {
    ++requests_;
    if (len < header + 5) return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
    const std::uint8_t* p = req + header;
    int read_addr = -1, read_n = 0, write_addr = -1, write_n = 0;
    const std::uint8_t* values = nullptr;
    std::uint16_t single = 0;
    switch (p[0]) {
      case MODBUS_FC_READ_HOLDING_REGISTERS:
        read_addr = be16(p + 1);
        read_n = be16(p + 3);
        break;
      case MODBUS_FC_WRITE_SINGLE_REGISTER:
        write_addr = be16(p + 1);
        write_n = 1;
        single = be16(p + 3);
        break;
      case MODBUS_FC_WRITE_MULTIPLE_REGISTERS:
        write_addr = be16(p + 1);
        write_n = be16(p + 3);
        values = p + 6;
        if (len < header + 6 + 2 * write_n) return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        break;
      case MODBUS_FC_WRITE_AND_READ_REGISTERS:
        read_addr = be16(p + 1);
        read_n = be16(p + 3);
        write_addr = be16(p + 5);
        write_n = be16(p + 7);
        values = p + 10;
        if (len < header + 10 + 2 * write_n) return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        break;
      default:
        return MODBUS_EXCEPTION_ILLEGAL_FUNCTION;
    }
    for (int i = 0; i < read_n; ++i)
      if (!readable(read_addr + i - o_.address_offset))
        return MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS;
    for (int i = 0; i < write_n; ++i)
      if (!writable(write_addr + i - o_.address_offset))
        return MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS;
    if (write_n == 0) return 0;

    // Into the map first (modbus_reply writes the same again), then the axes.
    for (int i = 0; i < write_n; ++i)
      regs(write_addr + i - o_.address_offset) = values != nullptr ? be16(values + 2 * i) : single;
    const int first = write_addr - o_.address_offset, last = first + write_n - 1;
    auto touched = [&](int rel) { return rel >= first && rel <= last; };
    bool command = false;
    for (int a = 0; a < o_.axes; ++a) {
      auto& ax = axes_[static_cast<std::size_t>(a)];
      const int base = reg::kCommandArea + a * reg::kCommandStride;
      if (touched(reg::kModesOfOperation + a))
        ax.set_mode(static_cast<std::int8_t>(regs(reg::kModesOfOperation + a) & 0xFF));
      if (touched(base + reg::kControlword)) {
        ax.set_controlword(regs(base + reg::kControlword));
        command = true;
      }
      if (touched(base + reg::kTargetPosition) || touched(base + reg::kTargetPosition + 1)) {
        const std::uint16_t two[2] = {regs(base + reg::kTargetPosition),
                                      regs(base + reg::kTargetPosition + 1)};
        ax.set_target(mb::get_i32(two, o_.word_order));
        command = true;
      }
    }
    if (touched(reg::kInterpolationPeriodValue) || touched(reg::kInterpolationPeriodExponent)) {
      const std::uint16_t two[2] = {regs(reg::kInterpolationPeriodValue),
                                    regs(reg::kInterpolationPeriodExponent)};
      const double s = mb::decode_interpolation_period(two);
      for (auto& ax : axes_) ax.set_interpolation_period(s);
    }
    if (command) last_command_ns_ = now;
    keep_persistent_fault();
    return 0;
  }

  // The read-only registers from the axes.
  void refresh() {
    std::vector<mb::AxisFeedback> fb(axes_.size());
    for (std::size_t a = 0; a < axes_.size(); ++a)
      fb[a] = {axes_[a].statusword(), axes_[a].position(), axes_[a].error_code()};
    mb::encode_feedback(fb, o_.word_order,
                        std::span(m_->tab_registers + reg::kFeedbackArea,
                                  static_cast<std::size_t>(map_.feedback_count())));
    for (std::size_t a = 0; a < axes_.size(); ++a)
      regs(reg::kModesDisplay + static_cast<int>(a)) =
          static_cast<std::uint16_t>(static_cast<std::uint8_t>(axes_[a].mode()));
  }

  std::uint64_t requests() const { return requests_; }
  std::uint64_t watchdog_stops() const { return watchdog_stops_; }
  std::int64_t last_command_ns() const { return last_command_ns_; }

 private:
  // A persistent fault comes back at once after a reset.
  void keep_persistent_fault() {
    if (!o_.fault_persistent || !fault_done_) return;
    auto& ax = axes_[static_cast<std::size_t>(o_.fault_axis - 1)];
    if (ax.state() != State::fault && ax.state() != State::fault_reaction_active)
      ax.inject_fault(o_.fault_code);
  }
  std::uint16_t& regs(int rel) { return m_->tab_registers[rel]; }
  bool readable(int rel) const {
    return writable(rel) ||
           (rel >= reg::kFeedbackArea &&
            rel < reg::kFeedbackArea + o_.axes * reg::kFeedbackStride) ||
           rel == reg::kAxisCount || rel == reg::kWatchdogMs ||
           (rel >= reg::kModesDisplay && rel < reg::kModesDisplay + o_.axes);
  }
  bool writable(int rel) const {
    return (rel >= reg::kCommandArea && rel < reg::kCommandArea + o_.axes * reg::kCommandStride) ||
           rel == reg::kInterpolationPeriodValue || rel == reg::kInterpolationPeriodExponent ||
           (rel >= reg::kModesOfOperation && rel < reg::kModesOfOperation + o_.axes);
  }

  Options o_;
  mb::RegisterMap map_;
  std::vector<vvs::drives::SimAxis> axes_;
  modbus_mapping_t* m_;
  std::vector<double> enabled_s_;
  std::int64_t last_step_ns_ = 0, last_command_ns_ = 0;
  bool fault_done_ = false;
  std::uint64_t requests_ = 0, watchdog_stops_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "sim-modbus-drives: a simulated multi-axis CiA 402 drive gateway on Modbus TCP/RTU."};
  Options o;
  std::string address = "127.0.0.1", rtu, parity = "even", word_order = "high_first";
  std::string fault_code = "0xFF00";
  int port = 1502, baud = 115200, stop_bits = 1, slave_id = 1, address_offset = 0;
  double watchdog_ms = 100, fault_after_ms = -1, lag_ms = 4, accel_deg_s2 = 500;
  double counts_per_rev = 1 << 20, gear_ratio = 100, following_window_deg = 0;
  std::vector<double> start_deg, speed_deg_s{85, 85, 100, 75, 130, 135, 135};
  app.add_option("--address", address, "TCP: IPv4 address to listen on");
  app.add_option("--port", port, "TCP: port (0: any)")->check(CLI::Range(0, 65535));
  app.add_option("--rtu", rtu, "RTU: serial device (e.g. /dev/pts/3) instead of TCP");
  app.add_option("--baud", baud, "RTU: baud rate")->check(CLI::Range(1200, 4000000));
  app.add_option("--parity", parity, "RTU: none|even|odd")
      ->check(CLI::IsMember({"none", "even", "odd"}));
  app.add_option("--stop-bits", stop_bits, "RTU: 1 or 2")->check(CLI::Range(1, 2));
  app.add_option("--slave-id", slave_id, "RTU: slave address")->check(CLI::Range(1, 247));
  app.add_option("--address-offset", address_offset, "added to every register number")
      ->check(CLI::Range(0, 65536 - reg::kMapSize));
  app.add_option("--word-order", word_order, "high_first|low_first")
      ->check(CLI::IsMember({"high_first", "low_first"}));
  app.add_option("--axes", o.axes, "axes served")->check(CLI::Range(1, mb::kMaxAxes));
  app.add_option("--watchdog-ms", watchdog_ms,
                 "quick stop after this long without a command (0: off)")
      ->check(CLI::Range(0.0, 60000.0));
  app.add_option("--start-deg", start_deg, "start position of each axis (deg), comma-separated")
      ->delimiter(',');
  app.add_option("--max-speed-deg-s", speed_deg_s, "speed limit of each axis (deg/s)")
      ->delimiter(',');
  app.add_option("--max-accel-deg-s2", accel_deg_s2, "acceleration limit (deg/s^2)")
      ->check(CLI::PositiveNumber);
  app.add_option("--lag-ms", lag_ms, "position-loop time constant")->check(CLI::PositiveNumber);
  app.add_option("--following-window-deg", following_window_deg, "following-error window (0: off)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--counts-per-rev", counts_per_rev, "motor encoder counts per revolution")
      ->check(CLI::PositiveNumber);
  app.add_option("--gear-ratio", gear_ratio, "motor revolutions per joint revolution")
      ->check(CLI::PositiveNumber);
  app.add_option("--fault-axis", o.fault_axis,
                 "axis (1-based) that --fault-after-ms / SIGUSR1 fault")
      ->check(CLI::Range(1, mb::kMaxAxes));
  app.add_option("--fault-code", fault_code, "CiA 402 error code of the injected fault");
  app.add_option("--fault-after-ms", fault_after_ms,
                 "fault the axis once after it has been in operation enabled this long");
  app.add_flag("--fault-persistent", o.fault_persistent,
               "the injected fault comes back after every reset");
  CLI11_PARSE(app, argc, argv);

  try {
    const unsigned long code = std::stoul(fault_code, nullptr, 0);
    if (code > 0xFFFF) throw std::out_of_range(fault_code);
    o.fault_code = static_cast<std::uint16_t>(code);
  } catch (const std::exception&) {
    std::fprintf(stderr, "sim-modbus-drives: --fault-code %s is not a 16-bit number\n",
                 fault_code.c_str());
    return 2;
  }
  if (o.fault_axis > o.axes) {
    std::fprintf(stderr, "sim-modbus-drives: --fault-axis %d, but only %d axes\n", o.fault_axis,
                 o.axes);
    return 2;
  }
  if (!start_deg.empty() && start_deg.size() != static_cast<std::size_t>(o.axes)) {
    std::fprintf(stderr, "sim-modbus-drives: --start-deg needs %d values\n", o.axes);
    return 2;
  }
  if (speed_deg_s.size() < static_cast<std::size_t>(o.axes))
    speed_deg_s.resize(8, speed_deg_s.back());
  o.address_offset = static_cast<std::uint16_t>(address_offset);
  o.word_order = word_order == "low_first" ? mb::WordOrder::low_first : mb::WordOrder::high_first;
  o.watchdog_s = watchdog_ms / 1e3;
  o.fault_after_s = fault_after_ms < 0 ? -1 : fault_after_ms / 1e3;

  // The axes, in counts.
  const double counts_per_rad = gear_ratio * counts_per_rev / (2 * std::numbers::pi);
  constexpr double deg = std::numbers::pi / 180;
  std::vector<vvs::drives::SimAxis> axes;
  for (int a = 0; a < o.axes; ++a) {
    vvs::drives::SimAxisParams p;
    p.max_velocity = speed_deg_s[static_cast<std::size_t>(a)] * deg * counts_per_rad;
    p.max_acceleration = accel_deg_s2 * deg * counts_per_rad;
    p.lag_s = lag_ms / 1e3;
    p.following_window = following_window_deg * deg * counts_per_rad;
    const double start = start_deg.empty() ? 0.0 : start_deg[static_cast<std::size_t>(a)];
    axes.emplace_back(p, static_cast<std::int32_t>(std::lround(start * deg * counts_per_rad)));
  }

  std::signal(SIGPIPE, SIG_IGN);
  vvs::install_stop_signals();
  struct sigaction sa {};
  sa.sa_handler = on_usr1;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGUSR1, &sa, nullptr);

  modbus_mapping_t* mapping =
      modbus_mapping_new_start_address(0, 0, 0, 0, o.address_offset, reg::kMapSize, 0, 0);
  if (mapping == nullptr) {
    std::fprintf(stderr, "sim-modbus-drives: %s\n", modbus_strerror(errno));
    return 1;
  }
  Gateway gw(o, axes, mapping);

  const bool is_rtu = !rtu.empty();
  modbus_t* ctx = nullptr;
  int listener = -1;
  if (is_rtu) {
    const char par = parity == "none" ? 'N' : parity == "odd" ? 'O' : 'E';
    ctx = modbus_new_rtu(rtu.c_str(), baud, par, 8, stop_bits);
    if (ctx == nullptr || modbus_set_slave(ctx, slave_id) != 0 || modbus_connect(ctx) != 0) {
      std::fprintf(stderr, "sim-modbus-drives: cannot open %s: %s\n", rtu.c_str(),
                   modbus_strerror(errno));
      return 1;
    }
  } else {
    ctx = modbus_new_tcp(address.c_str(), port);
    if (ctx != nullptr) listener = modbus_tcp_listen(ctx, 1);
    if (ctx == nullptr || listener < 0) {
      std::fprintf(stderr, "sim-modbus-drives: cannot listen on %s:%d: %s\n", address.c_str(), port,
                   modbus_strerror(errno));
      return 1;
    }
  }
  // A request, once it starts, must arrive whole: the byte timeout bounds the
  // wait inside one; the indication timeout bounds a receive that finds none.
  modbus_set_indication_timeout(ctx, 0, 500'000);
  modbus_set_byte_timeout(ctx, 0, 50'000);

  if (is_rtu) {
    say("serving RTU on " + rtu + " (" + std::to_string(baud) + " baud 8" +
        static_cast<char>(std::toupper(parity[0])) + std::to_string(stop_bits) + ", slave " +
        std::to_string(slave_id) + ", " + std::to_string(o.axes) + " axes)");
  } else {
    sockaddr_in sin{};
    socklen_t len = sizeof sin;
    ::getsockname(listener, reinterpret_cast<sockaddr*>(&sin), &len);
    say("listening on " + address + ":" + std::to_string(ntohs(sin.sin_port)));
    say("serving " + std::to_string(o.axes) + " axes, one client at a time");
  }

  std::vector<std::uint8_t> query(MODBUS_TCP_MAX_ADU_LENGTH);
  int client = is_rtu ? modbus_get_socket(ctx) : -1;
  std::uint64_t clients = 0, exceptions = 0;
  std::int64_t last_request_ns = 0;
  const int header = modbus_get_header_length(ctx);
  auto drop_client = [&](const char* why) {
    ::close(client);
    modbus_set_socket(ctx, -1);
    client = -1;
    say(std::string("client disconnected (") + why + ")");
  };

  while (!vvs::stop_requested()) {
    const std::int64_t now = vvs::monotonic_ns();
    gw.advance(now);
    // The listener only while no client is served, or the client has gone
    // silent (a master that vanished without closing must not block the next).
    const bool silent =
        client >= 0 &&
        now - last_request_ns >
            std::max<std::int64_t>(static_cast<std::int64_t>(o.watchdog_s * 1e9), 100'000'000);
    pollfd fds[2];
    nfds_t n = 0;
    if (client >= 0) fds[n++] = {client, POLLIN, 0};
    if (listener >= 0 && (client < 0 || silent)) fds[n++] = {listener, POLLIN, 0};
    if (::poll(fds, n, 1) < 0 && errno != EINTR) break;
    const bool client_ready = client >= 0 && (fds[0].revents & (POLLIN | POLLHUP | POLLERR));
    const bool listener_ready = n > 0 && fds[n - 1].fd == listener && (fds[n - 1].revents & POLLIN);

    if (client_ready) {
      const int rc = modbus_receive(ctx, query.data());
      const std::int64_t t = vvs::monotonic_ns();
      if (rc > 0) {
        last_request_ns = t;
        gw.advance(t);
        const int exception = gw.apply(query.data(), rc, header, t);
        gw.refresh();
        if (exception != 0) {
          ++exceptions;
          modbus_reply_exception(ctx, query.data(), static_cast<unsigned>(exception));
        } else {
          modbus_reply(ctx, query.data(), rc, mapping);
        }
      } else if (rc < 0 && errno != EINTR) {
        if (is_rtu)
          drain_line(client);  // a broken frame: wait for silence, take the next
        else
          drop_client(modbus_strerror(errno));
      }
    }
    if (listener_ready && client >= 0 && silent)
      drop_client("silent, and another client is waiting");
    if (listener_ready && client < 0) {
      int s = listener;
      if (modbus_tcp_accept(ctx, &s) >= 0) {
        client = modbus_get_socket(ctx);
        last_request_ns = vvs::monotonic_ns();
        ++clients;
        say("client connected");
      }
    }
  }
  say("summary requests=" + std::to_string(gw.requests()) + " exceptions=" +
      std::to_string(exceptions) + " watchdog_stops=" + std::to_string(gw.watchdog_stops()) +
      " clients=" + std::to_string(clients));
  if (client >= 0 && !is_rtu) ::close(client);
  if (listener >= 0) ::close(listener);
  modbus_close(ctx);
  modbus_free(ctx);
  modbus_mapping_free(mapping);
  return 0;
}
