#pragma once
// CanBus over the socketcand protocol (raw mode) on TCP: to a socketcand
// daemon in front of a real interface, or to fakecan-hub. open() connects,
// waits for "< hi >", opens the bus and enters raw mode (not real-time).
// send()/receive() are non-blocking and keep bounded buffers; a closed
// connection turns the state to disconnected. They still format and parse text
// in std::string, which can allocate: not yet fit for the 1 ms tick (the drives
// work moves this behind the bus thread or onto fixed buffers).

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
  SendStatus send(const CanFrame& f) noexcept override;
  bool receive(CanFrame& out) noexcept override;
  BusState state() const noexcept override { return state_; }
  std::string name() const override { return bus_ + "@" + host_ + ":" + std::to_string(port_); }
  std::uint64_t malformed() const { return malformed_; }

 private:
  bool pump() noexcept;  // read what the socket has; false if it closed
  std::string expect_reply(int timeout_ms);

  std::string host_;
  std::uint16_t port_;
  std::string bus_;
  int open_timeout_ms_;
  int fd_ = -1;
  BusState state_ = BusState::disconnected;
  SocketcandFramer framer_;
  std::string pending_out_;
  std::uint64_t malformed_ = 0;
};

}  // namespace vvs::can
