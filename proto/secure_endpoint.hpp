#pragma once
// One side of the host <-> controller link: a UDP socket, this side's sender
// session and the receiver for the peer's datagrams. Rejected datagrams are
// counted per reason and logged at most once per second per reason.
// Not real-time safe: use it from a network thread, never from the 1 ms tick.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "common/rate_limiter.hpp"
#include "proto/secure_channel.hpp"
#include "proto/udp_socket.hpp"

namespace vvs::proto {

struct EndpointOptions {
  UdpAddress bind;
  PeerRole self = PeerRole::host;
  PeerRole peer = PeerRole::controller;
  std::size_t max_datagram_bytes = kDefaultMaxDatagramBytes;
};

class SecureEndpoint {
 public:
  SecureEndpoint(const SharedKey& key, const EndpointOptions& options);

  // Seals and sends. False (and a rate-limited log line) if the envelope is too
  // large for one datagram or the kernel refused it.
  bool send(vvs::v1::Envelope& envelope, const UdpAddress& to);

  struct Received {
    vvs::v1::Envelope envelope;
    UdpAddress from;
  };
  // Waits up to timeout_ms for the next authentic datagram, dropping (and
  // counting) rejected ones on the way. False on time-out, also while a flood of
  // refused datagrams keeps arriving: the caller's schedule always comes first.
  bool receive(int timeout_ms, Received& out);

  const SecureReceiver& receiver() const { return receiver_; }
  const SecureSender& sender() const { return sender_; }
  UdpAddress local_address() const { return socket_.local_address(); }

 private:
  void log_reject(const SecureReceiver::Result& r, const UdpAddress& from);

  UdpSocket socket_;
  SecureSender sender_;
  SecureReceiver receiver_;
  std::vector<std::uint8_t> buffer_;
  std::array<RateLimiter, kVerdictCount> reject_log_;
  RateLimiter send_log_;
};

}  // namespace vvs::proto
