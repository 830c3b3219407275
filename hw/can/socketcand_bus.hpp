#pragma once
// CanBus over the socketcand protocol (raw mode) on TCP: to a socketcand
// daemon in front of a real interface, or to fakecan-hub. open() connects,
// waits for "< hi >", opens the bus and enters raw mode (not real-time: it
// resolves, connects, allocates its buffers and may throw).
// After open(), send() and receive() are fit for the 1 ms tick: non-blocking,
// no allocation (text is formatted and parsed in fixed buffers), no exceptions,
// no syscall but send/recv on the socket (text the socket could not take at
// once waits in a fixed buffer, sent on by the next send() or receive()). A
// closed connection turns the state to disconnected. Error frames (socketcand's
// "< error ... >", or a frame whose id has the error flag) move state() as
// next_bus_state() says, and are handed to receive() as frames with error = true.
// Extended RTR frames go out as the daemon passes them on (flag in the id);
// standard-id RTR ("sendrtr") and CAN FD ("fdsend") need a server that has them
// (fakecan-hub does; the daemon has fdsend in raw mode on FD interfaces).

#include <cstddef>
#include <memory>
#include <string>

#include "hw/can/can_bus.hpp"
#include "hw/can/socketcand_codec.hpp"

namespace vvs::can {

class SocketcandBus final : public CanBus {
 public:
  SocketcandBus(std::string host, std::uint16_t port, std::string bus, int open_timeout_ms = 2000);
  ~SocketcandBus() override;
  SocketcandBus(const SocketcandBus&) = delete;
  SocketcandBus& operator=(const SocketcandBus&) = delete;

  void open() override;
  // ok, queue_full (the output buffer is full: nothing of the frame was queued),
  // bus_off (state() is bus_off: not sent), disconnected, invalid (see sendable()).
  SendStatus send(const CanFrame& f) noexcept override;
  bool receive(CanFrame& out) noexcept override;
  BusState state() const noexcept override { return state_; }
  std::string name() const override { return bus_ + "@" + host_ + ":" + std::to_string(port_); }

  // The socket, for poll() (readable: receive() may have a frame); -1 before open().
  int native_handle() const noexcept { return fd_; }
  // Frame messages that did not parse, and "< error ... >" replies from the server
  // (e.g. a command it does not know).
  std::uint64_t malformed() const noexcept { return malformed_; }
  std::uint64_t server_errors() const noexcept { return server_errors_; }
  // Bytes formatted but not yet taken by the socket.
  std::size_t pending_output() const noexcept { return out_end_ - out_begin_; }

  static constexpr std::size_t kMaxPendingOutput = 64 * 1024;

 private:
  bool read_some() noexcept;  // one non-blocking recv into the framer; false if nothing came
  bool flush() noexcept;      // false if the connection broke
  std::string expect_reply(int timeout_ms);

  std::string host_;
  std::uint16_t port_;
  std::string bus_;
  int open_timeout_ms_;
  int fd_ = -1;
  BusState state_ = BusState::disconnected;
  SocketcandFramer framer_;
  std::unique_ptr<char[]> out_;  // kMaxPendingOutput bytes, allocated by open()
  std::size_t out_begin_ = 0, out_end_ = 0;
  std::uint64_t malformed_ = 0;
  std::uint64_t server_errors_ = 0;
};

}  // namespace vvs::can
