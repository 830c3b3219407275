#include "host/capture/stereo_pairer.hpp"

#include <stdexcept>

namespace vvs::capture {

StereoPairer::StereoPairer(std::int64_t max_skew_ns, std::size_t depth)
    : max_skew_ns_(max_skew_ns), depth_(depth) {
  if (max_skew_ns < 0) throw std::invalid_argument("StereoPairer: the skew must be >= 0");
  if (depth < 1) throw std::invalid_argument("StereoPairer: the depth must be >= 1");
}

void StereoPairer::push(int camera, cv::Mat image, std::int64_t time_ns) {
  if (camera != 0 && camera != 1) throw std::invalid_argument("StereoPairer: camera is 0 or 1");
  const auto c = static_cast<std::size_t>(camera);
  if (time_ns < last_ns_[c]) {  // a clock step or a reordered frame: never pair it
    ++dropped_skew_;
    return;
  }
  last_ns_[c] = time_ns;
  auto& q = queue_[c];
  q.push_back({std::move(image), time_ns});
  while (q.size() > depth_) {
    q.pop_front();
    ++dropped_skew_;
  }
}

bool StereoPairer::pop(StereoFrame& out) {
  auto& l = queue_[0];
  auto& r = queue_[1];
  while (!l.empty() && !r.empty()) {
    const std::int64_t d = l.front().time_ns - r.front().time_ns;
    if (d <= max_skew_ns_ && -d <= max_skew_ns_) {
      out.left = std::move(l.front().image);
      out.right = std::move(r.front().image);
      out.left_time_ns = l.front().time_ns;
      out.right_time_ns = r.front().time_ns;
      out.index = ++pairs_;
      out.sequence_frame = -1;
      l.pop_front();
      r.pop_front();
      return true;
    }
    // The earlier frame's partner would have to come before the other camera's
    // front, which has already arrived: it never will.
    (d < 0 ? l : r).pop_front();
    ++dropped_skew_;
  }
  return false;
}

}  // namespace vvs::capture
