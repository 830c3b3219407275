#include "proto/secure_endpoint.hpp"

#include <algorithm>
#include <cstring>
#include <utility>

#include <spdlog/spdlog.h>

#include "common/clock.hpp"

namespace vvs::proto {
namespace {

constexpr std::int64_t kLogIntervalNs = 1'000'000'000;

template <std::size_t... I>
std::array<RateLimiter, sizeof...(I)> make_limiters(std::index_sequence<I...>) {
  return {((void)I, RateLimiter(kLogIntervalNs))...};
}

}  // namespace

SecureEndpoint::SecureEndpoint(const SharedKey& key, const EndpointOptions& options)
    : socket_(options.bind),
      sender_(key, options.self, options.max_datagram_bytes),
      receiver_(key, options.peer, options.max_datagram_bytes),
      buffer_(options.max_datagram_bytes + 1),
      reject_log_(make_limiters(std::make_index_sequence<kVerdictCount>())),
      send_log_(kLogIntervalNs) {}

bool SecureEndpoint::send(vvs::v1::Envelope& envelope, const UdpAddress& to) {
  const auto datagram = sender_.seal(envelope);
  std::uint64_t suppressed = 0;
  if (datagram.empty()) {
    if (send_log_.allow(monotonic_ns(), suppressed)) {
      spdlog::error("not sent: a {} byte message does not fit the {} byte datagram limit",
                    envelope.ByteSizeLong(), receiver_.max_datagram_bytes());
    }
    return false;
  }
  const int err = socket_.send_to(datagram, to);
  if (err != 0) {
    if (send_log_.allow(monotonic_ns(), suppressed)) {
      spdlog::warn("send to {} failed: {} ({} similar suppressed)", to.to_string(),
                   std::strerror(err), suppressed);
    }
    return false;
  }
  return true;
}

bool SecureEndpoint::receive(int timeout_ms, Received& out) {
  const auto deadline = monotonic_ns() + std::int64_t{timeout_ms} * 1'000'000;
  for (;;) {
    const auto left_ms = std::max<std::int64_t>(0, (deadline - monotonic_ns()) / 1'000'000);
    const auto size = socket_.receive(buffer_, static_cast<int>(left_ms), &out.from);
    if (!size) {
      if (monotonic_ns() >= deadline) return false;
      continue;
    }
    // The buffer is one byte larger than the limit: a longer datagram is cut to
    // limit + 1 bytes, which open() still sees as oversized.
    const std::span<const std::uint8_t> datagram(buffer_.data(), std::min(*size, buffer_.size()));
    const auto r = receiver_.accept(datagram, out.envelope);
    if (r.verdict == Verdict::ok) {
      if (r.new_session) {
        spdlog::info("{} session {:016x} from {} started", to_string(r.header.sender),
                     r.header.session_id, out.from.to_string());
      }
      return true;
    }
    log_reject(r, out.from);
    // A flood of refused datagrams must not starve the caller's own schedule.
    if (monotonic_ns() >= deadline) return false;
  }
}

void SecureEndpoint::log_reject(const SecureReceiver::Result& r, const UdpAddress& from) {
  std::uint64_t suppressed = 0;
  auto& limiter = reject_log_[static_cast<std::size_t>(r.verdict)];
  if (!limiter.allow(monotonic_ns(), suppressed)) return;
  spdlog::warn("rejected datagram from {}: {} (total {}, {} suppressed since last report)",
               from.to_string(), to_string(r.verdict), receiver_.count(r.verdict), suppressed);
}

}  // namespace vvs::proto
