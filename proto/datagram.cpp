#include "proto/datagram.hpp"

#include <array>
#include <limits>

#include <sodium.h>

namespace vvs::proto {

std::string_view to_string(PeerRole role) {
  switch (role) {
    case PeerRole::host:
      return "host";
    case PeerRole::controller:
      return "controller";
  }
  return "unknown";
}

std::string_view to_string(Verdict v) {
  static constexpr std::array<std::string_view, kVerdictCount> names = {
      "ok",           "truncated",     "oversized",    "bad_magic", "bad_version",   "bad_length",
      "unknown_key",  "bad_mac",       "wrong_sender", "replayed",  "stale_session", "bad_payload",
      "wrong_schema", "future_session"};
  const auto i = static_cast<std::size_t>(v);
  return i < names.size() ? names[i] : "unknown";
}

std::size_t seal(const SharedKey& key, const DatagramHeader& h,
                 std::span<const std::uint8_t> payload, std::span<std::uint8_t> out) noexcept {
  if (payload.size() > std::numeric_limits<std::uint16_t>::max()) return 0;
  const std::size_t total = kOverheadBytes + payload.size();
  if (out.size() < total) return 0;
  std::uint8_t* p = out.data();
  p[0] = kMagic0;
  p[1] = kMagic1;
  p[2] = h.version;
  p[3] = static_cast<std::uint8_t>(h.sender);
  store_be(p + 4, h.key_id, 4);
  store_be(p + 8, h.session_id, 8);
  store_be(p + 16, h.sequence, 8);
  store_be(p + 24, payload.size(), 2);
  if (!payload.empty()) std::copy(payload.begin(), payload.end(), p + kHeaderBytes);
  crypto_auth_hmacsha256(p + kHeaderBytes + payload.size(), p, kHeaderBytes + payload.size(),
                         key.bytes().data());
  return total;
}

Opened open(const SharedKey& key, std::span<const std::uint8_t> d,
            std::size_t max_datagram_bytes) noexcept {
  Opened r;
  if (d.size() < kOverheadBytes) return r;  // truncated
  if (d.size() > max_datagram_bytes) {
    r.verdict = Verdict::oversized;
    return r;
  }
  const std::uint8_t* p = d.data();
  if (p[0] != kMagic0 || p[1] != kMagic1) {
    r.verdict = Verdict::bad_magic;
    return r;
  }
  r.header.version = p[2];
  r.header.sender = static_cast<PeerRole>(p[3]);
  r.header.key_id = static_cast<std::uint32_t>(load_be(p + 4, 4));
  r.header.session_id = load_be(p + 8, 8);
  r.header.sequence = load_be(p + 16, 8);
  r.header.payload_bytes = static_cast<std::uint16_t>(load_be(p + 24, 2));
  if (r.header.version != kTransportVersion) {
    r.verdict = Verdict::bad_version;
    return r;
  }
  if (kOverheadBytes + r.header.payload_bytes != d.size()) {
    r.verdict = Verdict::bad_length;
    return r;
  }
  if (r.header.key_id != key.id()) {
    r.verdict = Verdict::unknown_key;
    return r;
  }
  const std::size_t signed_bytes = kHeaderBytes + r.header.payload_bytes;
  if (crypto_auth_hmacsha256_verify(p + signed_bytes, p, signed_bytes, key.bytes().data()) != 0) {
    r.verdict = Verdict::bad_mac;
    return r;
  }
  r.verdict = Verdict::ok;
  r.payload = d.subspan(kHeaderBytes, r.header.payload_bytes);
  return r;
}

}  // namespace vvs::proto
