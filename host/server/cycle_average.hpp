#pragma once
// T of equations (15)-(16): the moving average of the last N image cycles, sent
// with every command so the controller's trajectory spans the real cycle.
// Fixed capacity, no allocation after construction.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace vvs::server {

class CycleAverage {
 public:
  // `window` cycles are averaged; until the first interval is seen, `initial_s`.
  CycleAverage(std::size_t window, double initial_s)
      : samples_(window, 0.0), initial_s_(initial_s) {}

  // Call once per frame with its time stamp (monotonic ns).
  void tick(std::int64_t time_ns) {
    if (has_last_) {
      const double dt = static_cast<double>(time_ns - last_ns_) * 1e-9;
      sum_ += dt - samples_[next_];
      samples_[next_] = dt;
      next_ = (next_ + 1) % samples_.size();
      if (count_ < samples_.size()) ++count_;
    }
    last_ns_ = time_ns;
    has_last_ = true;
  }

  double seconds() const { return count_ == 0 ? initial_s_ : sum_ / static_cast<double>(count_); }
  std::size_t samples() const { return count_; }

 private:
  std::vector<double> samples_;
  double initial_s_;
  double sum_ = 0.0;
  std::size_t next_ = 0;
  std::size_t count_ = 0;
  std::int64_t last_ns_ = 0;
  bool has_last_ = false;
};

}  // namespace vvs::server
