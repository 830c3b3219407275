#include "hw/canopen/canopen.hpp"

namespace vvs::canopen {

const char* sdo_abort_text(std::uint32_t code) noexcept {
  switch (code) {
    case kAbortToggle:
      return "toggle bit not alternated";
    case kAbortTimeout:
      return "SDO protocol timed out";
    case kAbortCommand:
      return "client/server command specifier not valid or unknown";
    case 0x05040002:
      return "invalid block size";
    case 0x05040005:
      return "out of memory";
    case kAbortUnsupported:
      return "unsupported access to an object";
    case kAbortWriteOnly:
      return "attempt to read a write-only object";
    case kAbortReadOnly:
      return "attempt to write a read-only object";
    case kAbortNoObject:
      return "object does not exist in the object dictionary";
    case kAbortNotMappable:
      return "object cannot be mapped to the PDO";
    case kAbortPdoLength:
      return "the mapped objects would exceed the PDO length";
    case 0x06040043:
      return "general parameter incompatibility";
    case 0x06040047:
      return "general internal incompatibility in the device";
    case 0x06060000:
      return "access failed due to a hardware error";
    case kAbortLength:
      return "data type does not match, length of service parameter does not match";
    case 0x06070012:
      return "data type does not match, length of service parameter too high";
    case 0x06070013:
      return "data type does not match, length of service parameter too low";
    case kAbortNoSubindex:
      return "sub-index does not exist";
    case kAbortRange:
      return "value range of parameter exceeded";
    case 0x06090031:
      return "value of parameter written too high";
    case 0x06090032:
      return "value of parameter written too low";
    case kAbortGeneral:
      return "general error";
    case 0x08000020:
      return "data cannot be transferred or stored to the application";
    case 0x08000021:
      return "data cannot be transferred or stored because of local control";
    case kAbortDeviceState:
      return "data cannot be transferred or stored because of the present device state";
  }
  return "unknown abort code";
}

const char* nmt_state_name(NmtState s) noexcept {
  switch (s) {
    case NmtState::boot_up:
      return "boot-up";
    case NmtState::stopped:
      return "stopped";
    case NmtState::operational:
      return "operational";
    case NmtState::pre_operational:
      return "pre-operational";
    case NmtState::unknown:
      return "unknown";
  }
  return "unknown";
}

}  // namespace vvs::canopen
