#pragma once
// A CAN bus as the CANopen master sees it. Backends: SocketCAN (kernels with
// AF_CAN), a socketcand client over TCP (a socketcand daemon or fakecan-hub),
// and SimBus (in-process, virtual time, for unit tests).
//   open()     not real-time: connect, set up filters
//   send()     non-blocking; a full queue is a status, not a wait
//   receive()  non-blocking; false when nothing is pending
// SocketcandBus and SocketCanBus also allocate nothing in send()/receive()
// after open() (tests prove it); SimBus, for unit tests only, queues in
// fixed inboxes and allocates nothing after set-up either.
// Errors come back as status; bus state (error passive, bus-off, lost) too.

#include <cstdint>
#include <string>

#include "hw/can/can_frame.hpp"

namespace vvs::can {

enum class BusState : std::uint8_t { active, error_passive, bus_off, disconnected };
// (clang-format misreads an attribute on an enum)
// clang-format off
enum class [[nodiscard]] SendStatus : std::uint8_t { ok, queue_full, bus_off, disconnected, invalid };
// clang-format on

class CanBus {
 public:
  virtual ~CanBus() = default;
  virtual void open() = 0;  // throws with a message naming the bus
  virtual SendStatus send(const CanFrame& f) noexcept = 0;
  virtual bool receive(CanFrame& out) noexcept = 0;
  virtual BusState state() const noexcept = 0;
  virtual std::string name() const = 0;
};

}  // namespace vvs::can
