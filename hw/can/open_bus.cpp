#include "hw/can/open_bus.hpp"

#include <charconv>
#include <stdexcept>

#include "hw/can/socketcan_bus.hpp"
#include "hw/can/socketcand_bus.hpp"

namespace vvs::can {
namespace {

[[noreturn]] void bad(std::string_view uri, const std::string& why) {
  throw std::invalid_argument("CAN bus '" + std::string(uri) + "': " + why +
                              "; expected socketcan:<interface>, socketcan-fd:<interface> or "
                              "socketcand://<host>[:<port>]/<bus> (e.g. socketcan:can0, "
                              "socketcand://127.0.0.1:29536/can0)");
}

// An interface or bus name: what Linux allows (1..15 characters, no '/', ':',
// spaces or control characters).
bool good_name(std::string_view n) {
  if (n.empty() || n.size() > 15 || n == "." || n == "..") return false;
  for (const char c : n) {
    if (c == '/' || c == ':' || c <= ' ' || c > '~') return false;
  }
  return true;
}

bool good_host(std::string_view h) {
  if (h.empty() || h.size() > 253) return false;
  for (const char c : h) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '-' || c == '_';
    if (!ok) return false;
  }
  return true;
}

bool good_ipv6(std::string_view h) {
  if (h.size() < 2 || h.find(':') == std::string_view::npos) return false;
  for (const char c : h) {
    const bool ok = (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F') || (c >= '0' && c <= '9') ||
                    c == ':' || c == '.';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

CanBusUri parse_can_bus_uri(std::string_view uri) {
  CanBusUri u;
  constexpr std::string_view kCan = "socketcan:", kCanFd = "socketcan-fd:", kCand = "socketcand://";
  if (uri.starts_with(kCand)) {
    u.kind = CanBusUri::Kind::socketcand;
    std::string_view rest = uri.substr(kCand.size());
    const auto slash = rest.find('/');
    if (slash == std::string_view::npos) bad(uri, "no bus after the host");
    std::string_view authority = rest.substr(0, slash);
    const std::string_view bus = rest.substr(slash + 1);
    if (!good_name(bus)) bad(uri, "bad bus name '" + std::string(bus) + "'");
    std::string_view port_text;
    if (authority.starts_with('[')) {
      const auto close = authority.find(']');
      if (close == std::string_view::npos) bad(uri, "unclosed '[' in the host");
      u.host = std::string(authority.substr(1, close - 1));
      if (!good_ipv6(u.host)) bad(uri, "bad IPv6 address '" + u.host + "'");
      const auto after = authority.substr(close + 1);
      if (!after.empty()) {
        if (!after.starts_with(':')) bad(uri, "expected ':<port>' after ']'");
        port_text = after.substr(1);
        if (port_text.empty()) bad(uri, "empty port");
      }
    } else {
      const auto colon = authority.find(':');
      u.host = std::string(authority.substr(0, colon));
      if (!good_host(u.host)) bad(uri, "bad host '" + u.host + "'");
      if (colon != std::string_view::npos) {
        port_text = authority.substr(colon + 1);
        if (port_text.empty()) bad(uri, "empty port");
      }
    }
    if (!port_text.empty()) {
      unsigned port = 0;
      const auto [p, ec] =
          std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
      if (ec != std::errc() || p != port_text.data() + port_text.size() || port == 0 ||
          port > 65535) {
        bad(uri, "bad port '" + std::string(port_text) + "' (1..65535)");
      }
      u.port = static_cast<std::uint16_t>(port);
    }
    u.interface = std::string(bus);
    return u;
  }
  std::string_view name;
  if (uri.starts_with(kCanFd)) {
    u.fd = true;
    name = uri.substr(kCanFd.size());
  } else if (uri.starts_with(kCan)) {
    name = uri.substr(kCan.size());
  } else {
    bad(uri, "unknown scheme");
  }
  if (!good_name(name)) bad(uri, "bad interface name '" + std::string(name) + "'");
  u.kind = CanBusUri::Kind::socketcan;
  u.interface = std::string(name);
  return u;
}

std::unique_ptr<CanBus> make_can_bus(std::string_view uri) {
  const CanBusUri u = parse_can_bus_uri(uri);
  if (u.kind == CanBusUri::Kind::socketcand) {
    return std::make_unique<SocketcandBus>(u.host, u.port, u.interface);
  }
  return std::make_unique<SocketCanBus>(u.interface, SocketCanOptions{.fd = u.fd, .filters = {}});
}

}  // namespace vvs::can
