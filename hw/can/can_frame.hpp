#pragma once
// One classic CAN or CAN FD frame, as every CanBus backend carries it.
// Plain value type; real-time safe.

#include <array>
#include <cstdint>

namespace vvs::can {

struct CanFrame {
  std::uint32_t id = 0;  // 11-bit, or 29-bit when extended
  bool extended = false;
  bool remote = false;      // RTR
  bool error = false;       // error frame (id holds the error class bits)
  bool fd = false;          // CAN FD: up to 64 data bytes
  std::uint8_t length = 0;  // data bytes
  std::array<std::uint8_t, 64> data{};
  std::int64_t timestamp_ns = 0;  // CLOCK_REALTIME when received, 0 if unknown
};

// Linux can_id flags (as socketcand writes them in the id field).
inline constexpr std::uint32_t kCanEffFlag = 0x80000000u;
inline constexpr std::uint32_t kCanRtrFlag = 0x40000000u;
inline constexpr std::uint32_t kCanErrFlag = 0x20000000u;

}  // namespace vvs::can
