#pragma once
// Hands stereo pairs from the capture thread to the estimation thread: one
// slot, newest wins. A pair the estimator had no time for is overwritten and
// counted (like a camera's frame the pipeline was too slow for), so the
// estimate always works on the freshest image. A lossless mailbox (recorded
// sources read as fast as they are estimated) makes the capture thread wait
// instead, so every frame is estimated. Buffers are swapped, not copied, so
// the two threads reuse each other's images.

#include <condition_variable>
#include <cstdint>
#include <mutex>

#include "host/capture/camera_source.hpp"

namespace vvs::server {

class FrameMailbox {
 public:
  explicit FrameMailbox(bool lossless = false) : lossless_(lossless) {}

  // Capture thread: deposit a pair (`frame` gets back an older buffer to
  // reuse). False once stop() was called (a lossless put waits until then).
  bool put(capture::StereoFrame& frame) {
    {
      std::unique_lock lock(mutex_);
      if (lossless_) taken_.wait(lock, [&] { return !full_ || stopped_; });
      if (stopped_) return false;
      if (full_) ++overwritten_;
      std::swap(slot_, frame);
      full_ = true;
    }
    ready_.notify_one();
    return true;
  }
  // Estimation thread: no more takes; releases a waiting put().
  void stop() {
    {
      std::lock_guard lock(mutex_);
      stopped_ = true;
    }
    taken_.notify_all();
  }
  // Capture thread: the source ended or failed; take() reports it once empty.
  void close(capture::ReadStatus why) {
    {
      std::lock_guard lock(mutex_);
      closed_ = why;
    }
    ready_.notify_one();
  }
  // Estimation thread: frame with the newest pair, timeout, or why it closed.
  capture::ReadStatus take(capture::StereoFrame& out, double timeout_s) {
    std::unique_lock lock(mutex_);
    ready_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                    [&] { return full_ || closed_ != capture::ReadStatus::frame; });
    if (full_) {
      std::swap(slot_, out);
      full_ = false;
      lock.unlock();
      taken_.notify_one();
      return capture::ReadStatus::frame;
    }
    return closed_ != capture::ReadStatus::frame ? closed_ : capture::ReadStatus::timeout;
  }
  std::uint64_t overwritten() const {
    std::lock_guard lock(mutex_);
    return overwritten_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable ready_, taken_;
  bool lossless_;
  bool stopped_ = false;
  capture::StereoFrame slot_;
  bool full_ = false;
  capture::ReadStatus closed_ = capture::ReadStatus::frame;  // frame: still open
  std::uint64_t overwritten_ = 0;
};

}  // namespace vvs::server
