#include "hw/modbus/register_map.hpp"

#include <cmath>

namespace vvs::modbus {

void put_i32(std::int32_t value, WordOrder order, std::span<std::uint16_t, 2> regs) noexcept {
  const auto u = static_cast<std::uint32_t>(value);
  const auto hi = static_cast<std::uint16_t>(u >> 16);
  const auto lo = static_cast<std::uint16_t>(u & 0xFFFFu);
  regs[0] = order == WordOrder::high_first ? hi : lo;
  regs[1] = order == WordOrder::high_first ? lo : hi;
}

std::int32_t get_i32(std::span<const std::uint16_t, 2> regs, WordOrder order) noexcept {
  const std::uint32_t hi = order == WordOrder::high_first ? regs[0] : regs[1];
  const std::uint32_t lo = order == WordOrder::high_first ? regs[1] : regs[0];
  return static_cast<std::int32_t>((hi << 16) | lo);  // two's complement (C++20)
}

bool encode_commands(std::span<const AxisCommand> cmd, WordOrder order,
                     std::span<std::uint16_t> regs) noexcept {
  if (regs.size() < cmd.size() * reg::kCommandStride) return false;
  for (std::size_t a = 0; a < cmd.size(); ++a) {
    auto block = regs.subspan(a * reg::kCommandStride, reg::kCommandStride);
    block[reg::kControlword] = cmd[a].controlword;
    put_i32(cmd[a].target, order, block.subspan<reg::kTargetPosition, 2>());
  }
  return true;
}

bool decode_commands(std::span<const std::uint16_t> regs, WordOrder order,
                     std::span<AxisCommand> cmd) noexcept {
  if (regs.size() < cmd.size() * reg::kCommandStride) return false;
  for (std::size_t a = 0; a < cmd.size(); ++a) {
    auto block = regs.subspan(a * reg::kCommandStride, reg::kCommandStride);
    cmd[a].controlword = block[reg::kControlword];
    cmd[a].target = get_i32(block.subspan<reg::kTargetPosition, 2>(), order);
  }
  return true;
}

bool encode_feedback(std::span<const AxisFeedback> fb, WordOrder order,
                     std::span<std::uint16_t> regs) noexcept {
  if (regs.size() < fb.size() * reg::kFeedbackStride) return false;
  for (std::size_t a = 0; a < fb.size(); ++a) {
    auto block = regs.subspan(a * reg::kFeedbackStride, reg::kFeedbackStride);
    block[reg::kStatusword] = fb[a].statusword;
    put_i32(fb[a].actual, order, block.subspan<reg::kPositionActual, 2>());
    block[reg::kErrorCode] = fb[a].error_code;
  }
  return true;
}

bool decode_feedback(std::span<const std::uint16_t> regs, WordOrder order,
                     std::span<AxisFeedback> fb) noexcept {
  if (regs.size() < fb.size() * reg::kFeedbackStride) return false;
  for (std::size_t a = 0; a < fb.size(); ++a) {
    auto block = regs.subspan(a * reg::kFeedbackStride, reg::kFeedbackStride);
    fb[a].statusword = block[reg::kStatusword];
    fb[a].actual = get_i32(block.subspan<reg::kPositionActual, 2>(), order);
    fb[a].error_code = block[reg::kErrorCode];
  }
  return true;
}

bool encode_interpolation_period(double period_s, std::span<std::uint16_t, 2> regs) noexcept {
  if (!(period_s > 0) || !std::isfinite(period_s)) return false;
  for (int exponent = -3; exponent >= -6; --exponent) {
    const double v = period_s * std::pow(10.0, -exponent);
    const double r = std::round(v);
    if (r >= 1 && r <= 65535 && std::abs(v - r) < 1e-6 * r) {
      regs[0] = static_cast<std::uint16_t>(r);
      regs[1] = static_cast<std::uint16_t>(static_cast<std::int16_t>(exponent));
      return true;
    }
  }
  return false;
}

double decode_interpolation_period(std::span<const std::uint16_t, 2> regs) noexcept {
  const auto exponent = static_cast<std::int16_t>(regs[1]);
  if (regs[0] == 0 || exponent > 0 || exponent < -9) return 0;
  return regs[0] * std::pow(10.0, exponent);
}

}  // namespace vvs::modbus
