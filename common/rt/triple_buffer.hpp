#pragma once
// Wait-free hand-off of the newest value from one producer thread to one
// consumer thread (the tick's state to telemetry, a bus master's newest
// process data between its I/O thread and the tick). Neither side ever blocks or allocates; the
// consumer always sees a complete value, the newest one published.

#include <array>
#include <atomic>
#include <cstdint>

namespace vvs::rt {

template <typename T>
class TripleBuffer {
 public:
  // Producer: fill `back()`, then publish().
  T& back() noexcept { return slots_[back_]; }
  void publish() noexcept {
    const std::uint8_t old =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = old & kIndex;
  }

  // Consumer: true if a value newer than the last one read was published; then
  // `front()` holds it until the next call.
  bool update() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t old = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = old & kIndex;
    return true;
  }
  const T& front() const noexcept { return slots_[front_]; }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0;   // producer's own
  std::uint8_t front_ = 1;  // consumer's own
  std::atomic<std::uint8_t> middle_{2};
  static_assert(std::atomic<std::uint8_t>::is_always_lock_free);
};

}  // namespace vvs::rt
