#include "hw/modbus/link_budget.hpp"

#include <array>
#include <cstdio>

namespace vvs::modbus {
namespace {

constexpr int kRtuFraming = 1 + 2;                 // slave address + CRC
constexpr int kMbapHeader = 7;                     // transaction, protocol, length, unit id
constexpr int kTcpSegmentOverhead = 38 + 20 + 20;  // Ethernet (with preamble, gap), IPv4, TCP
constexpr std::array kStandardBauds{1200,  2400,   4800,   9600,   19200, 38400,
                                    57600, 115200, 230400, 460800, 921600};

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
std::string ms(double s) {
  return fmt(s < 0.01 ? "%.2f ms" : "%.1f ms", s * 1e3);
}
std::string percent(double x) {
  return fmt("%.0f %%", x * 100);
}

LinkLoad cycle_load(const LinkSpec& link, int axes, double cycle_s) {
  const Transaction t = cycle_transaction(axes);
  return link_load(link, std::span(&t, 1), cycle_s);
}

}  // namespace

Transaction cycle_transaction(int axes) noexcept {
  return {10 + 6 * axes, 2 + 8 * axes};
}

int rtu_bits_per_character(const LinkSpec& link) noexcept {
  return 1 + link.data_bits + (link.parity == Parity::none ? 0 : 1) + link.stop_bits;
}

double rtu_character_s(const LinkSpec& link) noexcept {
  return rtu_bits_per_character(link) / static_cast<double>(link.baud);
}

double rtu_silent_interval_s(const LinkSpec& link) noexcept {
  return link.baud > 19200 ? 1.75e-3 : 3.5 * rtu_character_s(link);
}

LinkLoad link_load(const LinkSpec& link, std::span<const Transaction> per_cycle,
                   double cycle_s) noexcept {
  LinkLoad l;
  for (const Transaction& t : per_cycle) {
    if (link.transport == Transport::rtu) {
      l.request_bytes += kRtuFraming + t.request_pdu_bytes;
      l.response_bytes += kRtuFraming + t.response_pdu_bytes;
      l.gap_s += 2 * rtu_silent_interval_s(link);
    } else {
      l.request_bytes += kMbapHeader + t.request_pdu_bytes;
      l.response_bytes += kMbapHeader + t.response_pdu_bytes;
      l.wire_s += 2 * kTcpSegmentOverhead * 8 / link.tcp_bit_rate;
      l.gap_s += link.tcp_round_trip_s;
    }
  }
  const int bytes = l.request_bytes + l.response_bytes;
  l.wire_s += link.transport == Transport::rtu ? bytes * rtu_character_s(link)
                                               : bytes * 8 / link.tcp_bit_rate;
  l.busy_s = l.wire_s + l.gap_s;
  l.load = cycle_s > 0 ? l.busy_s / cycle_s : 0;
  return l;
}

std::string describe(const LinkSpec& link) {
  if (link.transport == Transport::tcp) return "TCP";
  const char parity = link.parity == Parity::none ? 'N' : link.parity == Parity::even ? 'E' : 'O';
  return "RTU " + std::to_string(link.baud) + " baud " + std::to_string(link.data_bits) + parity +
         std::to_string(link.stop_bits);
}

std::string check_link_budget(const LinkSpec& link, int axes, double cycle_s, double ceiling) {
  const LinkLoad l = cycle_load(link, axes, cycle_s);
  if (l.load <= ceiling) return "";

  std::string why = describe(link);
  if (link.transport == Transport::rtu)
    why += " (" + std::to_string(rtu_bits_per_character(link)) + " bits per character)";
  why += ", " + std::to_string(axes) + " axes, cycle " + ms(cycle_s) + ": one FC23 per cycle is " +
         std::to_string(l.request_bytes) + " request + " + std::to_string(l.response_bytes) +
         " response bytes, " + ms(l.wire_s) + " on the line + " + ms(l.gap_s) +
         (link.transport == Transport::rtu ? " of silent intervals" : " of round-trip allowance") +
         " = " + ms(l.busy_s) + " busy per cycle: link load " + percent(l.load) +
         " is above the ceiling of " + percent(ceiling) + " (max_link_load). Remedies: ";

  // A longer cycle.
  why += "a cycle of at least " + ms(l.busy_s / ceiling) + " (cycle_ms)";
  if (link.transport == Transport::rtu) {
    // A higher baud rate.
    int fits = 0;
    for (int b : kStandardBauds) {
      if (b <= link.baud) continue;
      LinkSpec faster = link;
      faster.baud = b;
      if (cycle_load(faster, axes, cycle_s).load <= ceiling) {
        fits = b;
        break;
      }
    }
    LinkSpec fastest = link;
    fastest.baud = kStandardBauds.back();
    if (fits != 0)
      why += "; a higher baud rate (" + std::to_string(fits) + " baud fits)";
    else if (link.baud < fastest.baud)
      why += "; no baud rate up to " + std::to_string(fastest.baud) + " is enough at this cycle (" +
             std::to_string(fastest.baud) +
             " baud: " + ms(cycle_load(fastest, axes, cycle_s).busy_s) + " busy)";
    // Fewer axes per line.
    int most = 0;
    for (int n = axes - 1; n >= 1 && most == 0; --n)
      if (cycle_load(link, n, cycle_s).load <= ceiling) most = n;
    if (most > 0)
      why += "; fewer axes per line (at most " + std::to_string(most) +
             " on one line at this cycle and baud rate)";
    else
      why += "; fewer axes per line does not suffice (even 1 axis needs " +
             ms(cycle_load(link, 1, cycle_s).busy_s) + ")";
    // Modbus TCP.
    LinkSpec tcp = link;
    tcp.transport = Transport::tcp;
    const LinkLoad t = cycle_load(tcp, axes, cycle_s);
    why += "; or Modbus TCP (" + ms(t.busy_s) + " busy with a round-trip allowance of " +
           ms(tcp.tcp_round_trip_s) + ": load " + percent(t.load) + ")";
  } else {
    why += "; or a gateway with a shorter round trip (tcp_round_trip_ms)";
  }
  return why;
}

}  // namespace vvs::modbus
