#pragma once
// CANopen (CiA 301) essentials the master and the simulated drives share:
// the predefined connection set's COB-IDs, NMT commands and states, SDO
// command specifiers and abort codes, and little-endian packing. Pure;
// real-time safe.

#include <cstdint>

#include "hw/can/can_frame.hpp"

namespace vvs::canopen {

// Predefined connection set (11-bit ids): function code + node id (1..127).
inline constexpr std::uint32_t kNmtId = 0x000;
inline constexpr std::uint32_t kSyncId = 0x080;
inline constexpr std::uint32_t kEmcyBase = 0x080;
inline constexpr std::uint32_t kTpdo1Base = 0x180;
inline constexpr std::uint32_t kRpdo1Base = 0x200;
inline constexpr std::uint32_t kSdoTxBase = 0x580;  // server -> client (drive answers)
inline constexpr std::uint32_t kSdoRxBase = 0x600;  // client -> server (master asks)
inline constexpr std::uint32_t kHeartbeatBase = 0x700;

inline constexpr std::uint8_t kMaxNode = 127;

// NMT commands (first byte of an NMT frame; second byte the node, 0 = all).
enum class NmtCommand : std::uint8_t {
  start = 0x01,
  stop = 0x02,
  enter_pre_operational = 0x80,
  reset_node = 0x81,
  reset_communication = 0x82,
};

// NMT states as a heartbeat carries them.
enum class NmtState : std::uint8_t {
  boot_up = 0x00,
  stopped = 0x04,
  operational = 0x05,
  pre_operational = 0x7F,
  unknown = 0xFF,
};

// SDO command specifiers (bits 7..5 of byte 0).
inline constexpr std::uint8_t kSdoCcsDownloadSegment = 0;  // client
inline constexpr std::uint8_t kSdoCcsInitDownload = 1;
inline constexpr std::uint8_t kSdoCcsInitUpload = 2;
inline constexpr std::uint8_t kSdoCcsUploadSegment = 3;
inline constexpr std::uint8_t kSdoCsAbort = 4;
inline constexpr std::uint8_t kSdoScsUploadSegment = 0;  // server
inline constexpr std::uint8_t kSdoScsDownloadSegment = 1;
inline constexpr std::uint8_t kSdoScsInitUpload = 2;
inline constexpr std::uint8_t kSdoScsInitDownload = 3;

// SDO abort codes (CiA 301, 7.2.4.3.17) used here.
inline constexpr std::uint32_t kAbortToggle = 0x05030000;
inline constexpr std::uint32_t kAbortTimeout = 0x05040000;
inline constexpr std::uint32_t kAbortCommand = 0x05040001;
inline constexpr std::uint32_t kAbortUnsupported = 0x06010000;
inline constexpr std::uint32_t kAbortWriteOnly = 0x06010001;
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002;
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;
inline constexpr std::uint32_t kAbortNotMappable = 0x06040041;
inline constexpr std::uint32_t kAbortPdoLength = 0x06040042;
inline constexpr std::uint32_t kAbortLength = 0x06070010;
inline constexpr std::uint32_t kAbortNoSubindex = 0x06090011;
inline constexpr std::uint32_t kAbortRange = 0x06090030;
inline constexpr std::uint32_t kAbortGeneral = 0x08000000;
inline constexpr std::uint32_t kAbortDeviceState = 0x08000022;

// The text of an abort code; static strings ("unknown abort code" otherwise).
const char* sdo_abort_text(std::uint32_t code) noexcept;
const char* nmt_state_name(NmtState s) noexcept;

constexpr std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 |
         std::uint32_t{p[3]} << 24;
}
constexpr std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | p[1] << 8);
}
constexpr void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
constexpr void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}

inline can::CanFrame make_frame(std::uint32_t id, std::uint8_t length) noexcept {
  can::CanFrame f;
  f.id = id;
  f.length = length;
  return f;
}
inline can::CanFrame nmt_frame(NmtCommand c, std::uint8_t node) noexcept {
  auto f = make_frame(kNmtId, 2);
  f.data[0] = static_cast<std::uint8_t>(c);
  f.data[1] = node;
  return f;
}

}  // namespace vvs::canopen
