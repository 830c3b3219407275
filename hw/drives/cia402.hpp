#pragma once
// CiA 402 (IEC 61800-7-201) power drive system profile: the controlword
// commands, the statusword decoding and the object indices the master and the
// simulated drives share. Pure constants and functions; real-time safe.

#include <cstdint>

namespace vvs::drives::cia402 {

// Objects (index; sub-index 0 unless noted).
inline constexpr std::uint16_t kErrorRegister = 0x1001;
inline constexpr std::uint16_t kHeartbeatConsumer = 0x1016;  // sub 1..n: node << 16 | ms
inline constexpr std::uint16_t kHeartbeatProducer = 0x1017;  // ms
inline constexpr std::uint16_t kErrorCode = 0x603F;
inline constexpr std::uint16_t kControlword = 0x6040;
inline constexpr std::uint16_t kStatusword = 0x6041;
inline constexpr std::uint16_t kModesOfOperation = 0x6060;
inline constexpr std::uint16_t kModesDisplay = 0x6061;
inline constexpr std::uint16_t kPositionActual = 0x6064;
inline constexpr std::uint16_t kFollowingErrorWindow = 0x6065;
inline constexpr std::uint16_t kTargetPosition = 0x607A;
inline constexpr std::uint16_t kInterpolationPeriod = 0x60C2;  // sub 1 value, sub 2 exponent
inline constexpr std::uint16_t kMaxProfileVelocity = 0x607F;
inline constexpr std::int8_t kModeCsp = 8;  // cyclic synchronous position

// Controlword commands (bits 0 switch on, 1 enable voltage, 2 quick stop (low
// active), 3 enable operation, 7 fault reset).
inline constexpr std::uint16_t kCmdShutdown = 0x0006;
inline constexpr std::uint16_t kCmdSwitchOn = 0x0007;
inline constexpr std::uint16_t kCmdEnableOperation = 0x000F;
inline constexpr std::uint16_t kCmdDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCmdQuickStop = 0x0002;
inline constexpr std::uint16_t kCmdFaultReset = 0x0080;  // acts on the rising edge of bit 7

// Statusword bits beyond the state: 7 warning, 9 remote, 10 target reached,
// 12 CSP "drive follows the target", 13 following error.
inline constexpr std::uint16_t kSwWarning = 1u << 7;
inline constexpr std::uint16_t kSwRemote = 1u << 9;
inline constexpr std::uint16_t kSwFollowsTarget = 1u << 12;
inline constexpr std::uint16_t kSwFollowingError = 1u << 13;

enum class State : std::uint8_t {
  not_ready_to_switch_on,
  switch_on_disabled,
  ready_to_switch_on,
  switched_on,
  operation_enabled,
  quick_stop_active,
  fault_reaction_active,
  fault,
};

// The state bits of a statusword for `s` (bits 0-3, 5, 6; voltage bit 4 set
// from ready to switch on on).
constexpr std::uint16_t state_bits(State s) noexcept {
  switch (s) {
    case State::not_ready_to_switch_on:
      return 0x0000;
    case State::switch_on_disabled:
      return 0x0040;
    case State::ready_to_switch_on:
      return 0x0031;
    case State::switched_on:
      return 0x0033;
    case State::operation_enabled:
      return 0x0037;
    case State::quick_stop_active:
      return 0x0017;
    case State::fault_reaction_active:
      return 0x001F;
    case State::fault:
      return 0x0018;
  }
  return 0;
}

constexpr State decode_state(std::uint16_t sw) noexcept {
  if ((sw & 0x4F) == 0x00) return State::not_ready_to_switch_on;
  if ((sw & 0x4F) == 0x40) return State::switch_on_disabled;
  if ((sw & 0x6F) == 0x21) return State::ready_to_switch_on;
  if ((sw & 0x6F) == 0x23) return State::switched_on;
  if ((sw & 0x6F) == 0x27) return State::operation_enabled;
  if ((sw & 0x6F) == 0x07) return State::quick_stop_active;
  if ((sw & 0x4F) == 0x0F) return State::fault_reaction_active;
  if ((sw & 0x4F) == 0x08) return State::fault;
  return State::not_ready_to_switch_on;  // reserved patterns: treat as not ready
}

// The controlword that moves a drive in state `s` one step towards operation
// enabled (a fault needs the fault-reset edge: see Cia402Master).
constexpr std::uint16_t next_command_towards_enabled(State s) noexcept {
  switch (s) {
    case State::switch_on_disabled:
      return kCmdShutdown;
    case State::ready_to_switch_on:
      return kCmdSwitchOn;
    case State::switched_on:
    case State::operation_enabled:
      return kCmdEnableOperation;
    case State::quick_stop_active:
      return kCmdDisableVoltage;
    default:
      return kCmdDisableVoltage;
  }
}

const char* state_name(State s) noexcept;
// "following error" etc. for the CiA 301 / 402 error codes the drives use;
// "unknown error" otherwise. Static strings: real-time safe.
const char* error_code_text(std::uint16_t code) noexcept;

}  // namespace vvs::drives::cia402
