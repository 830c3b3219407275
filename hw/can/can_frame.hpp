#pragma once
// One classic CAN or CAN FD frame, as every CanBus backend carries it.
// Plain value type; real-time safe.

#include <array>
#include <cstdint>

namespace vvs::can {

struct CanFrame {
  std::uint32_t id = 0;  // 11-bit, or 29-bit when extended; error class bits when error
  bool extended = false;
  bool remote = false;        // RTR: `length` is the requested DLC, no data
  bool error = false;         // error frame (id holds the error class bits, data the details)
  bool fd = false;            // CAN FD: up to 64 data bytes
  std::uint8_t fd_flags = 0;  // CAN FD only: kCanFdBrs | kCanFdEsi
  std::uint8_t length = 0;    // data bytes
  std::array<std::uint8_t, 64> data{};
  std::int64_t timestamp_ns = 0;  // CLOCK_REALTIME when received, 0 if unknown
};

// Linux can_id flags (as socketcand writes them in the id field).
inline constexpr std::uint32_t kCanEffFlag = 0x80000000u;
inline constexpr std::uint32_t kCanRtrFlag = 0x40000000u;
inline constexpr std::uint32_t kCanErrFlag = 0x20000000u;
inline constexpr std::uint32_t kCanSffMask = 0x000007FFu;
inline constexpr std::uint32_t kCanEffMask = 0x1FFFFFFFu;
// CAN FD frame flags (linux/can.h).
inline constexpr std::uint8_t kCanFdBrs = 0x01;  // bit rate switch
inline constexpr std::uint8_t kCanFdEsi = 0x02;  // error state indicator of the sender

// CAN FD carries 0..8, 12, 16, 20, 24, 32, 48 or 64 bytes; classic CAN 0..8.
constexpr bool valid_fd_length(unsigned n) noexcept {
  return n <= 8 || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 || n == 64;
}

// Whether a frame can go on a bus at all (what every backend's send() checks).
constexpr bool sendable(const CanFrame& f) noexcept {
  if (f.error) return false;  // error frames come from controllers, not from senders
  if (f.id > (f.extended ? kCanEffMask : kCanSffMask)) return false;
  if (f.fd) return !f.remote && valid_fd_length(f.length);
  return f.length <= 8;
}

}  // namespace vvs::can
