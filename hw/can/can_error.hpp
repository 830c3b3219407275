#pragma once
// SocketCAN error frames (linux/can/error.h): the classes and details the
// backends read, and how they move a bus's BusState. An error frame has the
// error flag in its can_id, the class bits in the rest of it, and 8 data bytes.
// Everything here is real-time safe.

#include <cstdint>

#include "hw/can/can_bus.hpp"
#include "hw/can/can_frame.hpp"

namespace vvs::can {

inline constexpr std::uint32_t kCanErrMask = 0x1FFFFFFFu;  // class bits
inline constexpr std::uint32_t kCanErrCrtl = 0x004;        // controller problem, data[1]
inline constexpr std::uint32_t kCanErrProt = 0x008;        // protocol violation, data[2..3]
inline constexpr std::uint32_t kCanErrBusOff = 0x040;
inline constexpr std::uint32_t kCanErrRestarted = 0x100;  // controller restarted after bus-off
inline constexpr std::uint8_t kCanErrDlc = 8;
// data[1] of a CAN_ERR_CRTL frame.
inline constexpr std::uint8_t kCanErrCrtlRxWarning = 0x04;
inline constexpr std::uint8_t kCanErrCrtlTxWarning = 0x08;
inline constexpr std::uint8_t kCanErrCrtlRxPassive = 0x10;
inline constexpr std::uint8_t kCanErrCrtlTxPassive = 0x20;
inline constexpr std::uint8_t kCanErrCrtlActive = 0x40;  // back to error active
// data[3] of a CAN_ERR_PROT frame: where the violation was seen.
inline constexpr std::uint8_t kCanErrProtLocCrcSeq = 0x08;

// An error frame of class `cls` with all detail bytes zero.
constexpr CanFrame error_frame(std::uint32_t cls) noexcept {
  CanFrame f;
  f.error = true;
  f.id = cls & kCanErrMask;
  f.length = kCanErrDlc;
  return f;
}

// The state after frame `f` arrived in state `s`:
//   CAN_ERR_BUSOFF -> bus_off; CAN_ERR_RESTARTED -> active;
//   CAN_ERR_CRTL with rx/tx passive in data[1] -> error_passive, with only
//   warning or "back to active" bits -> active (warning is still error active).
// A data frame heard while bus_off also means active again: a controller that is
// off the bus hears nothing, so this recovers when a RESTARTED frame is missed
// (an interface taken down and up). `disconnected` is never left here.
constexpr BusState next_bus_state(BusState s, const CanFrame& f) noexcept {
  if (s == BusState::disconnected) return s;
  if (!f.error) return s == BusState::bus_off ? BusState::active : s;
  if (f.id & kCanErrRestarted) s = BusState::active;
  if ((f.id & kCanErrCrtl) && f.length > 1) {
    const std::uint8_t c = f.data[1];
    if (c & (kCanErrCrtlRxPassive | kCanErrCrtlTxPassive)) {
      s = BusState::error_passive;
    } else if (c & (kCanErrCrtlRxWarning | kCanErrCrtlTxWarning | kCanErrCrtlActive)) {
      s = BusState::active;
    }
  }
  if (f.id & kCanErrBusOff) s = BusState::bus_off;
  return s;
}

}  // namespace vvs::can
