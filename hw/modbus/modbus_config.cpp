#include "hw/modbus/modbus_config.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "common/config_reader.hpp"
#include "controller/kinematics/robot_model.hpp"

namespace vvs::modbus {
namespace {

constexpr int kBauds[] = {1200,  2400,   4800,   9600,   19200, 38400,
                          57600, 115200, 230400, 460800, 921600};

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

bool in(double v, double lo, double hi) {
  return v >= lo && v <= hi;  // false for NaN
}

}  // namespace

ModbusEndpoint parse_modbus_uri(std::string_view uri) {
  ModbusEndpoint e;
  constexpr std::string_view tcp = "tcp://", rtu = "rtu:";
  if (uri.starts_with(tcp)) {
    const std::string_view rest = uri.substr(tcp.size());
    std::string_view host, port;
    if (rest.starts_with('[')) {  // [IPv6]:port
      const auto close = rest.find(']');
      if (close == std::string_view::npos || close + 1 >= rest.size() || rest[close + 1] != ':')
        throw std::invalid_argument("expected tcp://[ipv6]:port, got " + std::string(uri));
      host = rest.substr(1, close - 1);
      port = rest.substr(close + 2);
    } else {
      const auto colon = rest.rfind(':');
      if (colon == std::string_view::npos)
        throw std::invalid_argument("expected tcp://host:port (the port is required), got " +
                                    std::string(uri));
      host = rest.substr(0, colon);
      port = rest.substr(colon + 1);
    }
    int p = 0;
    const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
    if (host.empty() || ec != std::errc() || end != port.data() + port.size() || p < 1 || p > 65535)
      throw std::invalid_argument("expected tcp://host:port with a port in [1, 65535], got " +
                                  std::string(uri));
    e.transport = Transport::tcp;
    e.host = std::string(host);
    e.port = p;
    return e;
  }
  if (uri.starts_with(rtu)) {
    const std::string_view dev = uri.substr(rtu.size());
    if (!dev.starts_with('/') || dev.size() < 2)
      throw std::invalid_argument("expected rtu:/dev/<serial port>, got " + std::string(uri));
    e.transport = Transport::rtu;
    e.device = std::string(dev);
    return e;
  }
  throw std::invalid_argument("expected tcp://host:port or rtu:/dev/<serial port>, got " +
                              std::string(uri));
}

LinkSpec link_spec(const ModbusConfig& c) {
  LinkSpec l;
  l.transport = c.uri.starts_with("rtu:") ? Transport::rtu : Transport::tcp;
  l.baud = c.baud;
  l.parity = c.parity;
  l.data_bits = c.data_bits;
  l.stop_bits = c.stop_bits;
  l.tcp_round_trip_s = c.tcp_round_trip_s;
  return l;
}

RegisterMap register_map(const ModbusConfig& c, int axes) {
  return RegisterMap{c.address_offset, c.word_order, axes};
}

ConfigProblem find_problem(const ModbusConfig& c, int axes) {
  ModbusEndpoint ep;
  try {
    ep = parse_modbus_uri(c.uri);
  } catch (const std::invalid_argument& e) {
    return {"uri", e.what()};
  }
  if (axes < 1 || axes > kMaxAxes)
    return {"uri", "the register map holds 1 to " + std::to_string(kMaxAxes) + " axes, not " +
                       std::to_string(axes)};
  const bool rtu = ep.transport == Transport::rtu;
  if (rtu) {
    bool standard = false;
    for (int b : kBauds) standard = standard || b == c.baud;
    if (!standard) {
      std::string list;
      for (int b : kBauds) list += (list.empty() ? "" : ", ") + std::to_string(b);
      return {"baud", "expected one of {" + list + "}, got " + std::to_string(c.baud)};
    }
    if (c.data_bits != 8)
      return {"data_bits",
              "expected 8 (Modbus RTU sends 8 data bits), got " + std::to_string(c.data_bits)};
    if (c.stop_bits != 1 && c.stop_bits != 2)
      return {"stop_bits", "expected 1 or 2, got " + std::to_string(c.stop_bits)};
    if (c.slave_id < 1 || c.slave_id > 247)
      return {"slave_id",
              "expected an RTU slave address in [1, 247], got " + std::to_string(c.slave_id)};
  } else if (c.slave_id < 0 || (c.slave_id > 247 && c.slave_id != 255)) {
    return {"slave_id",
            "expected a TCP unit id in [0, 247] or 255, got " + std::to_string(c.slave_id)};
  }
  if (c.address_offset > 65536 - reg::kMapSize)
    return {"address_offset", "expected an integer in [0, " +
                                  std::to_string(65536 - reg::kMapSize) + "] (the map is " +
                                  std::to_string(reg::kMapSize) + " registers), got " +
                                  std::to_string(c.address_offset)};
  if (!in(c.cycle_s, 0.0005, 65.0))
    return {"cycle_ms", "expected a number in [0.5, 65000], got " + num(c.cycle_s * 1e3)};
  std::uint16_t period[2];
  if (!encode_interpolation_period(c.cycle_s, period))
    return {"cycle_ms", "expected a whole number of microseconds, got " + num(c.cycle_s * 1e3)};
  if (!in(c.response_timeout_s, 0.001, 10.0))
    return {"response_timeout_ms",
            "expected a number in [1, 10000], got " + num(c.response_timeout_s * 1e3)};
  if (!in(c.byte_timeout_s, 0.0005, 1.0))
    return {"byte_timeout_ms",
            "expected a number in [0.5, 1000], got " + num(c.byte_timeout_s * 1e3)};
  if (!in(c.link_lost_s, 0.002, 60.0))
    return {"link_lost_ms", "expected a number in [2, 60000], got " + num(c.link_lost_s * 1e3)};
  if (!in(c.max_link_load, 0.05, 1.0))
    return {"max_link_load", "expected a number in [0.05, 1], got " + num(c.max_link_load)};
  if (!in(c.tcp_round_trip_s, 0.0, 1.0))
    return {"tcp_round_trip_ms",
            "expected a number in [0, 1000], got " + num(c.tcp_round_trip_s * 1e3)};
  if (!in(c.activate_timeout_s, 0.01, 600.0))
    return {"activate_timeout_ms",
            "expected a number in [10, 600000], got " + num(c.activate_timeout_s * 1e3)};
  if (!in(c.reconnect_s, 0.001, 60.0))
    return {"reconnect_ms", "expected a number in [1, 60000], got " + num(c.reconnect_s * 1e3)};

  // The timeouts against each other and the cycle.
  if (c.byte_timeout_s > c.response_timeout_s)
    return {"byte_timeout_ms", num(c.byte_timeout_s * 1e3) +
                                   " is longer than response_timeout_ms (" +
                                   num(c.response_timeout_s * 1e3) + "): expected at most that"};
  if (c.link_lost_s < 2 * c.cycle_s || c.link_lost_s <= c.response_timeout_s)
    return {"link_lost_ms",
            num(c.link_lost_s * 1e3) + " is too short: expected more than response_timeout_ms (" +
                num(c.response_timeout_s * 1e3) + ") and at least two cycles (" +
                num(2 * c.cycle_s * 1e3) + " ms), so that one late answer is not a lost link"};
  const LinkSpec link = link_spec(c);
  if (rtu) {
    // The answer cannot start before the request is on the line and the silent
    // interval has passed; bytes of a frame come one character apart.
    const Transaction t = cycle_transaction(axes);
    const double first_byte =
        (3 + t.request_pdu_bytes) * rtu_character_s(link) + rtu_silent_interval_s(link);
    if (c.response_timeout_s <= first_byte)
      return {"response_timeout_ms", num(c.response_timeout_s * 1e3) + " is too short for " +
                                         describe(link) + ": the cycle's request alone takes " +
                                         num(first_byte * 1e3) +
                                         " ms on the line with the silent interval; expected more"};
    const double t15 = c.baud > 19200 ? 0.75e-3 : 1.5 * rtu_character_s(link);
    if (c.byte_timeout_s <= t15)
      return {"byte_timeout_ms",
              num(c.byte_timeout_s * 1e3) + " is not above the inter-character time-out of " +
                  describe(link) + " (" + num(t15 * 1e3) + " ms); expected more"};
  }
  const std::string budget = check_link_budget(link, axes, c.cycle_s, c.max_link_load);
  if (!budget.empty()) return {"cycle_ms", "link budget: " + budget};
  return {};
}

void validate(const ModbusConfig& c, int axes) {
  const ConfigProblem p = find_problem(c, axes);
  if (!p.key.empty()) throw std::invalid_argument("modbus." + p.key + ": " + p.what);
}

ModbusConfig read_modbus_config(ConfigSection& s) {
  ModbusConfig c;
  c.uri = s.text("uri");
  ModbusEndpoint ep;
  try {
    ep = parse_modbus_uri(c.uri);
  } catch (const std::invalid_argument& e) {
    s.fail("uri", e.what());
  }
  const bool rtu = ep.transport == Transport::rtu;
  for (const char* key : {"baud", "parity", "data_bits", "stop_bits"})
    if (!rtu && s.has(key)) s.fail(key, "only for rtu: URIs (the uri is " + c.uri + ")");
  if (rtu && s.has("tcp_round_trip_ms"))
    s.fail("tcp_round_trip_ms", "only for tcp:// URIs (the uri is " + c.uri + ")");

  if (rtu) {
    c.baud = static_cast<int>(s.integer("baud", 1200, 921600, c.baud));
    const std::string parity = s.choice("parity", {"none", "even", "odd"}, "even");
    c.parity = parity == "none" ? Parity::none : parity == "odd" ? Parity::odd : Parity::even;
    c.data_bits = static_cast<int>(s.integer("data_bits", 8, 8, c.data_bits));
    c.stop_bits = static_cast<int>(s.integer("stop_bits", 1, 2, c.stop_bits));
    c.slave_id = static_cast<int>(s.integer("slave_id", 1, 247, c.slave_id));
  } else {
    c.slave_id = static_cast<int>(s.integer("slave_id", 0, 255, c.slave_id));
    c.tcp_round_trip_s = s.number("tcp_round_trip_ms", 0, 1000, c.tcp_round_trip_s * 1e3) / 1e3;
  }
  c.address_offset = static_cast<std::uint16_t>(
      s.integer("address_offset", 0, 65536 - reg::kMapSize, c.address_offset));
  c.word_order = s.choice("word_order", {"high_first", "low_first"}, "high_first") == "low_first"
                     ? WordOrder::low_first
                     : WordOrder::high_first;
  c.cycle_s = s.number("cycle_ms", 0.5, 65000, c.cycle_s * 1e3) / 1e3;
  c.response_timeout_s =
      s.number("response_timeout_ms", 1, 10000, c.response_timeout_s * 1e3) / 1e3;
  c.byte_timeout_s = s.number("byte_timeout_ms", 0.5, 1000, c.byte_timeout_s * 1e3) / 1e3;
  c.link_lost_s = s.number("link_lost_ms", 2, 60000, c.link_lost_s * 1e3) / 1e3;
  c.max_link_load = s.number("max_link_load", 0.05, 1, c.max_link_load);
  c.activate_timeout_s =
      s.number("activate_timeout_ms", 10, 600000, c.activate_timeout_s * 1e3) / 1e3;
  c.reconnect_s = s.number("reconnect_ms", 1, 60000, c.reconnect_s * 1e3) / 1e3;

  const ConfigProblem p = find_problem(c, kin::kJoints);
  if (!p.key.empty()) s.fail(p.key, p.what);
  return c;
}

}  // namespace vvs::modbus
