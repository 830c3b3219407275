#pragma once
// Pairs the left and right cameras' frames by capture time, for sources that
// capture the two cameras independently (two V4L2 devices, two threads).
// A pair is two frames at most `max_skew` apart. A frame that cannot have a
// partner any more (the other camera's next frame is later than it by more
// than the skew) is dropped and counted: that is a camera hiccup, and pairing
// it with a frame from another moment would give the estimator two views of
// different scenes. Each camera's queue holds `depth` frames; older ones are
// dropped (counted) when nobody pops.
//
// Pure logic, one thread (callers lock); allocates only in the queues' growth.

#include <cstdint>
#include <deque>

#include <opencv2/core.hpp>

#include "host/capture/camera_source.hpp"

namespace vvs::capture {

class StereoPairer {
 public:
  explicit StereoPairer(std::int64_t max_skew_ns, std::size_t depth = 4);

  // camera 0 = left, 1 = right. Timestamps of one camera must not go back
  // (a frame older than the camera's last is dropped and counted).
  void push(int camera, cv::Mat image, std::int64_t time_ns);
  // The oldest complete pair, if there is one; out.index counts pairs from 1.
  bool pop(StereoFrame& out);

  std::uint64_t dropped_skew() const { return dropped_skew_; }
  std::uint64_t pairs() const { return pairs_; }

 private:
  struct Stamped {
    cv::Mat image;
    std::int64_t time_ns;
  };
  std::int64_t max_skew_ns_;
  std::size_t depth_;
  std::deque<Stamped> queue_[2];
  std::int64_t last_ns_[2] = {INT64_MIN, INT64_MIN};
  std::uint64_t dropped_skew_ = 0, pairs_ = 0;
};

}  // namespace vvs::capture
