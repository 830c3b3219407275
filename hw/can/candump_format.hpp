#pragma once
// One frame as a line of candump's log format (can-utils `candump -L`, the
// format canplayer and log2asc read):
//   (1436509052.249713) can0 123#DEADBEEF        standard id, 3 hex digits
//   (1436509052.249713) can0 18FF0001#01         extended id, 8 hex digits
//   (1436509052.249713) can0 123#R   / 123#R4    RTR, with its DLC when not 0
//   (1436509052.249713) can0 20000040#0000000000000000   error frame: flag in the id
//   (1436509052.249713) can0 123##1DEADBEEF      CAN FD: '##', flags nibble, data
// Seconds are zero-padded to 10 digits, as candump writes them. Real-time
// safe (no allocation).

#include <cstddef>
#include <string>
#include <string_view>

#include "hw/can/can_frame.hpp"

namespace vvs::can {

// The line with its '\n' into out[0, cap): its length, or 0 if cap is too small.
std::size_t format_candump_line(const CanFrame& f, std::string_view interface, char* out,
                                std::size_t cap) noexcept;
std::string candump_line(const CanFrame& f, std::string_view interface);  // without '\n'

}  // namespace vvs::can
