#pragma once
// The holding-register map of the multi-axis Modbus drive gateway that
// sim-modbus-drives simulates (docs/protocol.md, "Modbus register map"). It is
// laid out so that one cycle is one FC23 (read/write multiple registers) for
// all axes: the command words of every axis are one contiguous block, the
// feedback words of every axis another, so the master writes the one and reads
// the other in a single transaction. Each area holds one block per axis at
//   area start + address_offset + axis · stride   (axis 0 = joint 1).
// Words are CiA 402: controlword, statusword, error code (0x603F), target and
// actual position (int32 counts, two registers in the configured word order).
// Pure encode/decode functions: real-time safe (no allocation, no exceptions).

#include <cstdint>
#include <span>

namespace vvs::modbus {

enum class WordOrder : std::uint8_t {
  high_first,  // register n holds bits 31..16, register n+1 bits 15..0 (Modbus "big endian")
  low_first,   // register n holds bits 15..0 ("word swapped")
};

// Register numbers relative to the map's address_offset.
namespace reg {
// Command area, written by the master every cycle: per axis controlword, target position.
inline constexpr std::uint16_t kCommandArea = 0;
inline constexpr std::uint16_t kCommandStride = 3;
inline constexpr std::uint16_t kControlword = 0;     // within an axis block
inline constexpr std::uint16_t kTargetPosition = 1;  // two registers
// Feedback area, read-only, read every cycle: per axis statusword, actual position, error code.
inline constexpr std::uint16_t kFeedbackArea = 32;
inline constexpr std::uint16_t kFeedbackStride = 4;
inline constexpr std::uint16_t kStatusword = 0;
inline constexpr std::uint16_t kPositionActual = 1;  // two registers
inline constexpr std::uint16_t kErrorCode = 3;
// Set-up area, written at activation: the interpolation period (CiA 402 0x60C2:
// value · 10^exponent s) and each axis's mode of operation (0x6060, display 0x6061).
inline constexpr std::uint16_t kSetupArea = 64;
inline constexpr std::uint16_t kInterpolationPeriodValue = 64;
inline constexpr std::uint16_t kInterpolationPeriodExponent = 65;  // int16, e.g. -3
inline constexpr std::uint16_t kAxisCount = 66;                    // read-only
inline constexpr std::uint16_t kWatchdogMs = 67;                   // read-only
inline constexpr std::uint16_t kModesOfOperation = 72;             // + axis
inline constexpr std::uint16_t kModesDisplay = 80;                 // + axis, read-only
inline constexpr std::uint16_t kMapSize = 88;
}  // namespace reg

// The areas leave room for this many axes (8 feedback blocks of 4 in 32 registers).
inline constexpr int kMaxAxes = 8;

struct AxisCommand {
  std::uint16_t controlword = 0;
  std::int32_t target = 0;  // counts
};

struct AxisFeedback {
  std::uint16_t statusword = 0;
  std::int32_t actual = 0;  // counts
  std::uint16_t error_code = 0;
};

struct RegisterMap {
  std::uint16_t address_offset = 0;  // added to every register number
  WordOrder word_order = WordOrder::high_first;
  int axes = 7;

  // Absolute register addresses, as on the wire.
  constexpr int address(int relative) const noexcept { return address_offset + relative; }
  constexpr int command_start() const noexcept { return address(reg::kCommandArea); }
  constexpr int command_count() const noexcept { return axes * reg::kCommandStride; }
  constexpr int command_base(int axis) const noexcept {
    return command_start() + axis * reg::kCommandStride;
  }
  constexpr int feedback_start() const noexcept { return address(reg::kFeedbackArea); }
  constexpr int feedback_count() const noexcept { return axes * reg::kFeedbackStride; }
  constexpr int feedback_base(int axis) const noexcept {
    return feedback_start() + axis * reg::kFeedbackStride;
  }
  constexpr int mode_address(int axis) const noexcept {
    return address(reg::kModesOfOperation + axis);
  }
  constexpr int mode_display_address(int axis) const noexcept {
    return address(reg::kModesDisplay + axis);
  }
};

// One int32 in two registers.
void put_i32(std::int32_t value, WordOrder order, std::span<std::uint16_t, 2> regs) noexcept;
std::int32_t get_i32(std::span<const std::uint16_t, 2> regs, WordOrder order) noexcept;

// The command area image of `cmd.size()` axes (the master encodes, the gateway
// decodes). Return false, touching nothing, if `regs` is shorter than
// cmd.size() · kCommandStride.
bool encode_commands(std::span<const AxisCommand> cmd, WordOrder order,
                     std::span<std::uint16_t> regs) noexcept;
bool decode_commands(std::span<const std::uint16_t> regs, WordOrder order,
                     std::span<AxisCommand> cmd) noexcept;
// The feedback area image (the gateway encodes, the master decodes).
bool encode_feedback(std::span<const AxisFeedback> fb, WordOrder order,
                     std::span<std::uint16_t> regs) noexcept;
bool decode_feedback(std::span<const std::uint16_t> regs, WordOrder order,
                     std::span<AxisFeedback> fb) noexcept;

// The interpolation period in the two set-up registers (value, exponent) as
// CiA 402 0x60C2 has it: the coarsest exponent of -3..-6 that holds `period_s`
// exactly in 16 bits (2 ms -> 2·10^-3; 2.5 ms -> 25·10^-4). False if none does.
bool encode_interpolation_period(double period_s, std::span<std::uint16_t, 2> regs) noexcept;
// 0 for an exponent outside -9..0 or a zero value.
double decode_interpolation_period(std::span<const std::uint16_t, 2> regs) noexcept;

}  // namespace vvs::modbus
