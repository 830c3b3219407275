#pragma once
// Clocks read at the edges. Real-time safe (vDSO clock_gettime).
// Wall time (CLOCK_REALTIME) stamps what crosses machines (capture and send times):
// both PCs are expected to be synchronised (PTP/NTP) for cross-machine latencies.
// Monotonic time (CLOCK_MONOTONIC) measures intervals inside one process.

#include <cstdint>

#include <time.h>

namespace vvs {

inline std::int64_t clock_ns(clockid_t id) noexcept {
  timespec ts{};
  ::clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
inline std::int64_t wall_time_ns() noexcept {
  return clock_ns(CLOCK_REALTIME);
}
inline std::int64_t monotonic_ns() noexcept {
  return clock_ns(CLOCK_MONOTONIC);
}

}  // namespace vvs
