#include "hw/drives/cia402.hpp"

namespace vvs::drives::cia402 {

const char* state_name(State s) noexcept {
  switch (s) {
    case State::not_ready_to_switch_on:
      return "not ready to switch on";
    case State::switch_on_disabled:
      return "switch on disabled";
    case State::ready_to_switch_on:
      return "ready to switch on";
    case State::switched_on:
      return "switched on";
    case State::operation_enabled:
      return "operation enabled";
    case State::quick_stop_active:
      return "quick stop active";
    case State::fault_reaction_active:
      return "fault reaction active";
    case State::fault:
      return "fault";
  }
  return "?";
}

const char* error_code_text(std::uint16_t code) noexcept {
  // CiA 301 / CiA 402 error code classes; the specific codes the drives raise.
  switch (code) {
    case 0x0000:
      return "no error";
    case 0x2310:
      return "continuous over-current";
    case 0x3210:
      return "DC link over-voltage";
    case 0x3220:
      return "DC link under-voltage";
    case 0x4310:
      return "drive over-temperature";
    case 0x5441:
      return "safe torque off active";
    case 0x7305:
      return "position encoder error";
    case 0x8110:
      return "CAN overrun (frames lost)";
    case 0x8120:
      return "CAN in error passive";
    case 0x8130:
      return "heartbeat or life guard error";
    case 0x8140:
      return "recovered from bus-off";
    case 0x8611:
      return "following error";
    case 0xFF00:
      return "device-specific error";
  }
  switch (code & 0xF000) {
    case 0x2000:
      return "current error";
    case 0x3000:
      return "voltage error";
    case 0x4000:
      return "temperature error";
    case 0x5000:
      return "device hardware error";
    case 0x6000:
      return "device software error";
    case 0x7000:
      return "additional module error";
    case 0x8000:
      return "monitoring error";
    case 0x9000:
      return "external error";
  }
  return "unknown error";
}

}  // namespace vvs::drives::cia402
