#pragma once
// The authenticated datagram: a fixed header, the payload, and an HMAC-SHA-256
// over both. Pure functions on byte spans; real-time safe (no allocation, no
// exceptions). Layout (big-endian), see docs/protocol.md:
//   0 magic "VV" | 2 version | 3 sender role | 4 key id (u32) | 8 session id (u64)
//   16 sequence (u64) | 24 payload length (u16) | 26 payload | 26+n MAC (32 bytes)

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "proto/shared_key.hpp"

namespace vvs::proto {

inline constexpr std::uint8_t kMagic0 = 'V';
inline constexpr std::uint8_t kMagic1 = 'V';
inline constexpr std::uint8_t kTransportVersion = 1;
inline constexpr std::size_t kHeaderBytes = 26;
inline constexpr std::size_t kMacBytes = 32;
inline constexpr std::size_t kOverheadBytes = kHeaderBytes + kMacBytes;
// Fits one Ethernet frame with IPv4/IPv6 and UDP headers: no IP fragmentation.
inline constexpr std::size_t kDefaultMaxDatagramBytes = 1400;
inline constexpr std::size_t kLargestUdpPayload = 65507;

// Big-endian field access for the header (and for tools that forge headers).
inline void store_be(std::uint8_t* p, std::uint64_t v, int bytes) noexcept {
  for (int i = bytes - 1; i >= 0; --i, v >>= 8) p[i] = static_cast<std::uint8_t>(v & 0xffu);
}
inline std::uint64_t load_be(const std::uint8_t* p, int bytes) noexcept {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  return v;
}

enum class PeerRole : std::uint8_t { host = 1, controller = 2 };
std::string_view to_string(PeerRole role);

struct DatagramHeader {
  std::uint8_t version = kTransportVersion;
  PeerRole sender = PeerRole::host;
  std::uint32_t key_id = 0;
  std::uint64_t session_id = 0;
  std::uint64_t sequence = 0;
  std::uint16_t payload_bytes = 0;
};

// Why a datagram was refused. The order follows the checks: the cheapest and
// unauthenticated first; nothing after bad_mac is reached without the key.
enum class Verdict : std::uint8_t {
  ok = 0,
  truncated,       // shorter than header + MAC
  oversized,       // longer than the configured maximum
  bad_magic,       // not ours
  bad_version,     // transport version this build does not speak
  bad_length,      // payload length field disagrees with the datagram size
  unknown_key,     // key id is not the configured key's
  bad_mac,         // forged or corrupted
  wrong_sender,    // authentic, but from a peer role we do not accept (reflection)
  replayed,        // sequence not above the last one of its session
  stale_session,   // a session older than the current one from that sender
  bad_payload,     // authentic but the protobuf does not parse
  wrong_schema,    // authentic, parses, but schema version differs
  future_session,  // a session starting implausibly far ahead of our clock
};
inline constexpr std::size_t kVerdictCount = static_cast<std::size_t>(Verdict::future_session) + 1;
std::string_view to_string(Verdict v);

// Writes the sealed datagram into `out`; returns its size, or 0 if `out` is too
// small or the payload exceeds what the length field can hold.
std::size_t seal(const SharedKey& key, const DatagramHeader& header,
                 std::span<const std::uint8_t> payload, std::span<std::uint8_t> out) noexcept;

struct Opened {
  Verdict verdict = Verdict::truncated;
  DatagramHeader header;
  std::span<const std::uint8_t> payload;  // valid only when verdict == ok
};

// Checks structure, key id and MAC (constant time). Sessions, sequence numbers,
// roles and payload are the caller's (SecureReceiver's) business.
Opened open(const SharedKey& key, std::span<const std::uint8_t> datagram,
            std::size_t max_datagram_bytes) noexcept;

}  // namespace vvs::proto
