#include "proto/secure_channel.hpp"

#include <stdexcept>
#include <string>

#include <sodium.h>

#include "common/clock.hpp"
#include "proto/sodium_init.hpp"

namespace vvs::proto {
namespace {

void check_max(std::size_t max_datagram_bytes) {
  if (max_datagram_bytes < kOverheadBytes + 64 || max_datagram_bytes > kLargestUdpPayload) {
    throw std::invalid_argument("max datagram size " + std::to_string(max_datagram_bytes) +
                                " outside [" + std::to_string(kOverheadBytes + 64) + ", " +
                                std::to_string(kLargestUdpPayload) + "]");
  }
}

std::uint64_t fresh_session_id() {
  ensure_sodium();
  const auto wall_ms = static_cast<std::uint64_t>(wall_time_ns() / 1'000'000);
  return make_session_id(wall_ms, static_cast<std::uint16_t>(randombytes_uniform(65536)));
}

}  // namespace

SecureSender::SecureSender(const SharedKey& key, PeerRole self, std::size_t max_datagram_bytes)
    : SecureSender(key, self, max_datagram_bytes, fresh_session_id()) {}

SecureSender::SecureSender(const SharedKey& key, PeerRole self, std::size_t max_datagram_bytes,
                           std::uint64_t session_id)
    : key_(key) {
  check_max(max_datagram_bytes);
  header_.sender = self;
  header_.key_id = key.id();
  header_.session_id = session_id;
  header_.sequence = 1;
  payload_.resize(max_datagram_bytes - kOverheadBytes);
  datagram_.resize(max_datagram_bytes);
}

std::span<const std::uint8_t> SecureSender::seal(vvs::v1::Envelope& envelope) {
  envelope.set_schema_version(vvs::v1::SCHEMA_VERSION_CURRENT);
  const auto size = envelope.ByteSizeLong();
  if (size > payload_.size()) return {};
  if (!envelope.SerializeToArray(payload_.data(), static_cast<int>(size))) return {};
  header_.payload_bytes = static_cast<std::uint16_t>(size);
  const std::size_t n =
      proto::seal(key_, header_, std::span(payload_.data(), size), std::span(datagram_));
  if (n == 0) return {};
  ++header_.sequence;
  return {datagram_.data(), n};
}

SecureReceiver::SecureReceiver(const SharedKey& key, PeerRole accepted_sender,
                               std::size_t max_datagram_bytes)
    : key_(key), accepted_(accepted_sender), max_bytes_(max_datagram_bytes) {
  check_max(max_datagram_bytes);
}

SecureReceiver::Result SecureReceiver::accept(std::span<const std::uint8_t> datagram,
                                              vvs::v1::Envelope& out) {
  out.Clear();
  const Opened opened = open(key_, datagram, max_bytes_);
  Result r{opened.verdict, false, opened.header};
  if (r.verdict != Verdict::ok) return finish(r);
  if (opened.header.sender != accepted_) {
    r.verdict = Verdict::wrong_sender;
    return finish(r);
  }
  const auto replay = guard_.check(opened.header.session_id, opened.header.sequence,
                                   static_cast<std::uint64_t>(wall_time_ns() / 1'000'000));
  r.verdict = replay.verdict;
  r.new_session = replay.new_session;
  if (r.verdict != Verdict::ok) return finish(r);
  // Parse in place so a long-lived `out` reuses its memory datagram after datagram.
  if (!out.ParseFromArray(opened.payload.data(), static_cast<int>(opened.payload.size())) ||
      out.body_case() == vvs::v1::Envelope::BODY_NOT_SET) {
    r.verdict = Verdict::bad_payload;
  } else if (out.schema_version() != vvs::v1::SCHEMA_VERSION_CURRENT) {
    r.verdict = Verdict::wrong_schema;
  }
  if (r.verdict != Verdict::ok) out.Clear();
  return finish(r);
}

std::uint64_t SecureReceiver::rejected_total() const {
  std::uint64_t total = 0;
  for (std::size_t i = 1; i < counts_.size(); ++i) total += counts_[i];
  return total;
}

void SecureReceiver::fill(vvs::v1::RejectCounts& out) const {
  out.set_truncated(count(Verdict::truncated));
  out.set_oversized(count(Verdict::oversized));
  out.set_bad_magic(count(Verdict::bad_magic));
  out.set_bad_version(count(Verdict::bad_version));
  out.set_bad_length(count(Verdict::bad_length));
  out.set_unknown_key(count(Verdict::unknown_key));
  out.set_bad_mac(count(Verdict::bad_mac));
  out.set_wrong_sender(count(Verdict::wrong_sender));
  out.set_replayed(count(Verdict::replayed));
  out.set_stale_session(count(Verdict::stale_session));
  out.set_bad_payload(count(Verdict::bad_payload));
  out.set_wrong_schema(count(Verdict::wrong_schema));
  out.set_future_session(count(Verdict::future_session));
  static_assert(kVerdictCount == 14, "a new Verdict needs a RejectCounts field here");
}

}  // namespace vvs::proto
