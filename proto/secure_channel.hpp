#pragma once
// Envelope <-> authenticated datagram, with per-sender replay protection and
// per-reason reject counters. Buffers are sized once at construction; sealing and
// accepting allocate only inside protobuf. Not real-time safe (protobuf); the
// controller calls these from its network thread, never from the 1 ms tick.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "proto/datagram.hpp"
#include "proto/replay_guard.hpp"
#include "proto/shared_key.hpp"
#include "proto/vvs.pb.h"

namespace vvs::proto {

class SecureSender {
 public:
  // Starts a new session: its id is made from the wall clock and 16 random bits.
  SecureSender(const SharedKey& key, PeerRole self, std::size_t max_datagram_bytes);
  // Explicit session id, for tests and tools that must replay a sender.
  SecureSender(const SharedKey& key, PeerRole self, std::size_t max_datagram_bytes,
               std::uint64_t session_id);

  // Stamps the current schema version into `envelope`, serialises and seals it.
  // Returns the datagram (valid until the next call), or an empty span if it
  // would exceed the maximum datagram size; the sequence number advances only
  // when a datagram is produced.
  std::span<const std::uint8_t> seal(vvs::v1::Envelope& envelope);

  std::uint64_t session_id() const { return header_.session_id; }
  std::uint64_t next_sequence() const { return header_.sequence; }

 private:
  SharedKey key_;
  DatagramHeader header_;
  std::vector<std::uint8_t> payload_;
  std::vector<std::uint8_t> datagram_;
};

class SecureReceiver {
 public:
  SecureReceiver(const SharedKey& key, PeerRole accepted_sender, std::size_t max_datagram_bytes);

  struct Result {
    Verdict verdict = Verdict::truncated;
    bool new_session = false;  // first datagram of a (re)started sender
    DatagramHeader header;     // meaningful from bad_version on
  };
  // Checks, in order: structure, key id, MAC, sender role, replay, payload, schema.
  // `out` holds the envelope when the verdict is ok and is cleared otherwise.
  // Every verdict is counted.
  Result accept(std::span<const std::uint8_t> datagram, vvs::v1::Envelope& out);

  std::uint64_t count(Verdict v) const { return counts_[static_cast<std::size_t>(v)]; }
  std::uint64_t rejected_total() const;
  void fill(vvs::v1::RejectCounts& out) const;
  std::size_t max_datagram_bytes() const { return max_bytes_; }

 private:
  Result finish(Result r) {
    ++counts_[static_cast<std::size_t>(r.verdict)];
    return r;
  }
  SharedKey key_;
  PeerRole accepted_;
  std::size_t max_bytes_;
  ReplayGuard guard_;
  std::array<std::uint64_t, kVerdictCount> counts_{};
};

}  // namespace vvs::proto
