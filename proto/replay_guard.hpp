#pragma once
// Replay protection for one authenticated sender. Call only after the MAC checked
// out, so a forger can neither open a session nor advance a sequence.
// A session id is (sender's wall-clock ms at start << 16 | 16 random bits): a
// restarted sender gets a newer id, which replaces the current session, and
// datagrams of any older session are refused from then on. Real-time safe.

#include <cstdint>

#include "proto/datagram.hpp"

namespace vvs::proto {

inline std::uint64_t session_start_ms(std::uint64_t session_id) {
  return session_id >> 16;
}
// A new session id for a sender starting at `wall_ms` with 16 random bits.
inline std::uint64_t make_session_id(std::uint64_t wall_ms, std::uint16_t random) {
  return (wall_ms << 16) | random;
}

class ReplayGuard {
 public:
  // A session claiming to start further than this ahead of the receiver's clock is
  // refused: accepting it would lock the genuine sender out (every later session
  // would look older) until the receiver restarts.
  static constexpr std::uint64_t kMaxFutureMs = 10'000;

  struct Result {
    Verdict verdict;
    bool new_session;  // the sender (re)started: the caller may want to log it
  };

  // `now_ms`: the receiver's wall clock (ms since the Unix epoch).
  Result check(std::uint64_t session_id, std::uint64_t sequence, std::uint64_t now_ms) noexcept {
    if (session_id != session_ && session_start_ms(session_id) > now_ms + kMaxFutureMs) {
      return {Verdict::future_session, false};
    }
    if (!has_session_ || session_start_ms(session_id) > session_start_ms(session_)) {
      has_session_ = true;
      session_ = session_id;
      last_sequence_ = sequence;
      return {Verdict::ok, true};
    }
    if (session_id != session_) return {Verdict::stale_session, false};
    if (sequence <= last_sequence_) return {Verdict::replayed, false};
    last_sequence_ = sequence;
    return {Verdict::ok, false};
  }

  bool has_session() const { return has_session_; }
  std::uint64_t session() const { return session_; }
  std::uint64_t last_sequence() const { return last_sequence_; }

 private:
  bool has_session_ = false;
  std::uint64_t session_ = 0;
  std::uint64_t last_sequence_ = 0;
};

}  // namespace vvs::proto
