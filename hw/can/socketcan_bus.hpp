#pragma once
// CanBus on a Linux SocketCAN interface (can0, vcan0, ...): a PF_CAN / SOCK_RAW
// / CAN_RAW socket. Needs a kernel with AF_CAN (without one the code still
// builds and its tests skip with a message).
//   open()     not real-time: creates and binds the socket, sets the receive
//              filters, CAN FD (CAN_RAW_FD_FRAMES) if asked for, all error
//              frame classes (CAN_RAW_ERR_FILTER) and receive timestamps
//              (SO_TIMESTAMPNS); throws naming the interface and the errno text.
//   send()     non-blocking write(); a full transmit queue (EAGAIN, ENOBUFS)
//              is queue_full; an interface gone down is disconnected.
//   receive()  non-blocking recvmsg() into stack buffers, kernel timestamp in
//              timestamp_ns; error frames move state() (next_bus_state()) and
//              are handed on with error = true.
// send()/receive() allocate nothing, never throw and make no syscall but the
// one write/recvmsg: fit for the 1 ms tick.
// Frames this socket sent are not received by it (CAN_RAW_RECV_OWN_MSGS off),
// as on fakecan-hub; other sockets on the host do see them (kernel loopback).

#include <cstdint>
#include <string>
#include <vector>

#include "hw/can/can_bus.hpp"

namespace vvs::can {

// Receive filter: a frame passes when (frame id & mask) == (id & mask), for
// standard frames when `extended` is false, extended frames when it is true.
// No filters: every frame passes. Error frames pass regardless.
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;  // 0x7FF / 0x1FFFFFFF: exactly this id
  bool extended = false;
};

struct SocketCanOptions {
  bool fd = false;                 // CAN FD frames too (the interface needs MTU 72)
  std::vector<CanFilter> filters;  // empty: everything
};

class SocketCanBus final : public CanBus {
 public:
  // Throws std::invalid_argument for a name no interface can have (empty, or
  // longer than 15 characters, or with '/' or spaces).
  explicit SocketCanBus(std::string interface, SocketCanOptions options = {});
  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  void open() override;
  // ok, queue_full, disconnected (interface down or gone, or not opened),
  // invalid (see sendable(); CAN FD frames without options.fd).
  SendStatus send(const CanFrame& f) noexcept override;
  bool receive(CanFrame& out) noexcept override;
  BusState state() const noexcept override { return state_; }
  std::string name() const override {
    return (options_.fd ? "socketcan-fd:" : "socketcan:") + interface_;
  }

  int native_handle() const noexcept { return fd_; }  // for poll(); -1 before open()
  // Frames the kernel dropped because this socket's receive queue was full
  // (SO_RXQ_OVFL), and reads of a size that is no CAN frame.
  std::uint32_t rx_overflows() const noexcept { return rx_overflows_; }
  std::uint64_t malformed() const noexcept { return malformed_; }

 private:
  [[noreturn]] void fail(const std::string& what, int err);

  std::string interface_;
  SocketCanOptions options_;
  int fd_ = -1;
  BusState state_ = BusState::disconnected;
  std::uint32_t rx_overflows_ = 0;
  std::uint64_t malformed_ = 0;
};

}  // namespace vvs::can
