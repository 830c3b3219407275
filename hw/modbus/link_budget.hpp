#pragma once
// How much of each cycle the Modbus link is busy with the cyclic transactions,
// and the refusal of configurations that leave too little headroom. Modbus is
// request/response with one master: the line (RTU) or the gateway (TCP) serves
// one transaction at a time, so the load is the busy time per cycle over the
// cycle period.
//   RTU: every character is 1 start + 8 data + parity (0 or 1) + stop (1 or 2)
//        bits (the Modbus spec wants 11: 8E1, 8O1 or 8N2); a frame is slave
//        address + PDU + CRC (2), followed by the 3.5-character silent interval
//        (fixed at 1.75 ms above 19200 baud, as the Modbus serial-line spec
//        recommends), so a transaction is request + t3.5 + response + t3.5.
//   TCP: a frame is the MBAP header (7 bytes, with the unit id) + PDU, plus 78
//        bytes of Ethernet, IPv4 and TCP framing at `tcp_bit_rate`; the busy time
//        is dominated by the configured round-trip allowance (the gateway's
//        turnaround and the stacks), one per transaction.
// Pure functions; not real-time (check_link_budget builds a message).

#include <cstdint>
#include <span>
#include <string>

namespace vvs::modbus {

enum class Transport : std::uint8_t { tcp, rtu };
enum class Parity : std::uint8_t { none, even, odd };

struct LinkSpec {
  Transport transport = Transport::tcp;
  int baud = 115200;  // RTU
  Parity parity = Parity::even;
  int data_bits = 8;
  int stop_bits = 1;
  double tcp_round_trip_s = 0.0005;  // TCP: allowance per transaction
  double tcp_bit_rate = 100e6;       // TCP: the Ethernet link
};

// Byte counts of one transaction's request and response PDUs (function code +
// data, without the transport's framing).
struct Transaction {
  int request_pdu_bytes = 0;
  int response_pdu_bytes = 0;
};

// The one transaction of a cycle: FC23 writing the command area (3 registers
// per axis) and reading the feedback area (4 registers per axis).
//   request  = function, read address, read count, write address, write count,
//              byte count, 2 · 3 · axes bytes = 10 + 6 · axes
//   response = function, byte count, 2 · 4 · axes bytes = 2 + 8 · axes
Transaction cycle_transaction(int axes) noexcept;

struct LinkLoad {
  int request_bytes = 0;   // ADU bytes per cycle, all transactions
  int response_bytes = 0;  // ADU bytes per cycle
  double wire_s = 0;       // the frames themselves
  double gap_s = 0;        // RTU silent intervals, or the TCP round-trip allowances
  double busy_s = 0;       // wire_s + gap_s
  double load = 0;         // busy_s / cycle_s
};

int rtu_bits_per_character(const LinkSpec& link) noexcept;
double rtu_character_s(const LinkSpec& link) noexcept;
double rtu_silent_interval_s(const LinkSpec& link) noexcept;  // t3.5
LinkLoad link_load(const LinkSpec& link, std::span<const Transaction> per_cycle,
                   double cycle_s) noexcept;
// "RTU 115200 baud 8E1" or "TCP".
std::string describe(const LinkSpec& link);

// Empty if one cycle_transaction(axes) per cycle loads the link at most
// `ceiling` (0..1); otherwise why not, with the figures (bytes, busy time,
// load, ceiling) and the remedies: the shortest cycle that fits, the lowest
// standard baud rate that fits, how many axes one line can carry, Modbus TCP.
std::string check_link_budget(const LinkSpec& link, int axes, double cycle_s, double ceiling);

}  // namespace vvs::modbus
