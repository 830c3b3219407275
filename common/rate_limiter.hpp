#pragma once
// Lets one event through per interval and counts the ones it holds back, so a
// flood of bad datagrams costs one log line per second, not one per datagram.
// Real-time safe: no allocation, no locks, no syscalls (the caller passes the time).

#include <cstdint>

namespace vvs {

class RateLimiter {
 public:
  explicit RateLimiter(std::int64_t interval_ns) : interval_ns_(interval_ns) {}

  // True if the event at `now_ns` may be reported; then `suppressed` is how many
  // events were held back since the last report.
  bool allow(std::int64_t now_ns, std::uint64_t& suppressed) {
    if (reported_ && now_ns - last_ns_ < interval_ns_) {
      ++held_;
      return false;
    }
    suppressed = held_;
    held_ = 0;
    last_ns_ = now_ns;
    reported_ = true;
    return true;
  }

 private:
  std::int64_t interval_ns_;
  std::int64_t last_ns_ = 0;
  std::uint64_t held_ = 0;
  bool reported_ = false;
};

}  // namespace vvs
