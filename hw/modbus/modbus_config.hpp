#pragma once
// The `modbus:` section of a controller config: where the drive gateway is
// (tcp://host:port or rtu:/dev/ttyX with the serial settings), its register map
// options, the cycle, the timeouts and the link budget ceiling. Parsed strictly;
// every cross-field check (timeouts against each other and the line, the link
// budget) is part of validation, so a ModbusConfig that passed is usable.
// Not real-time (set-up only).
//
//   modbus:
//     uri: tcp://127.0.0.1:1502   # or rtu:/dev/ttyUSB0 (required)
//     baud: 115200                # rtu only; parity, data_bits, stop_bits too
//     parity: even                # none|even|odd
//     data_bits: 8
//     stop_bits: 1
//     slave_id: 1                 # RTU address 1..247, or the TCP unit id 0..255
//     address_offset: 0
//     word_order: high_first      # high_first|low_first
//     cycle_ms: 2
//     response_timeout_ms: 20
//     byte_timeout_ms: 5
//     link_lost_ms: 50
//     max_link_load: 0.70
//     tcp_round_trip_ms: 0.5      # tcp only: the budget's allowance per transaction
//     activate_timeout_ms: 2000
//     reconnect_ms: 100

#include <string>
#include <string_view>

#include "hw/modbus/link_budget.hpp"
#include "hw/modbus/register_map.hpp"

namespace vvs {
class ConfigSection;
}

namespace vvs::modbus {

struct ModbusEndpoint {
  Transport transport = Transport::tcp;
  std::string host;    // tcp
  int port = 0;        // tcp
  std::string device;  // rtu
};

// "tcp://host:port" (host a name, an IPv4 address or [IPv6]) or "rtu:/dev/...".
// Throws std::invalid_argument saying what is wrong and what is expected.
ModbusEndpoint parse_modbus_uri(std::string_view uri);

struct ModbusConfig {
  std::string uri = "tcp://127.0.0.1:1502";
  int baud = 115200;
  Parity parity = Parity::even;
  int data_bits = 8;
  int stop_bits = 1;
  int slave_id = 1;
  std::uint16_t address_offset = 0;
  WordOrder word_order = WordOrder::high_first;
  double cycle_s = 0.002;
  double response_timeout_s = 0.020;
  double byte_timeout_s = 0.005;
  double link_lost_s = 0.050;  // transactions failing this long: bus_lost
  double max_link_load = 0.70;
  double tcp_round_trip_s = 0.0005;
  double activate_timeout_s = 2.0;
  double reconnect_s = 0.1;  // between reconnection attempts after the link is lost
};

// The budget's view of the link (the transport from the uri).
LinkSpec link_spec(const ModbusConfig& c);
RegisterMap register_map(const ModbusConfig& c, int axes);

// The first problem of `c` for `axes` axes as (key, what), key as in the YAML
// section; an empty key if there is none. Ranges, the uri, the timeouts against
// the cycle and the line, the link budget.
struct ConfigProblem {
  std::string key;
  std::string what;
};
ConfigProblem find_problem(const ModbusConfig& c, int axes);
// Throws std::invalid_argument "modbus.<key>: <what>" for the first problem.
void validate(const ModbusConfig& c, int axes);

// Reads and validates the section (7 axes); errors name file: modbus.key.
ModbusConfig read_modbus_config(ConfigSection& s);

}  // namespace vvs::modbus
