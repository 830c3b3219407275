#pragma once
// The CanBus a URI names, as configuration files and command lines give it:
//   socketcan:can0                      SocketCAN interface, classic CAN
//   socketcan-fd:can0                   SocketCAN interface, CAN FD frames too
//   socketcand://127.0.0.1:29536/can0   socketcand server or fakecan-hub, bus can0
//                                       (host a name, IPv4 or [IPv6]; port 29536
//                                       when left out)
// Set-up only (not real-time). The bus comes back not yet opened: call open().
// A malformed URI throws std::invalid_argument naming it and the forms above.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "hw/can/can_bus.hpp"

namespace vvs::can {

inline constexpr std::uint16_t kSocketcandDefaultPort = 29536;

struct CanBusUri {
  enum class Kind : std::uint8_t { socketcan, socketcand };
  Kind kind = Kind::socketcan;
  bool fd = false;        // socketcan-fd:
  std::string interface;  // socketcan: the interface; socketcand: the bus
  std::string host;       // socketcand only (IPv6 without the brackets)
  std::uint16_t port = kSocketcandDefaultPort;
};

CanBusUri parse_can_bus_uri(std::string_view uri);
std::unique_ptr<CanBus> make_can_bus(std::string_view uri);

}  // namespace vvs::can
