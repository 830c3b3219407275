#include "host/capture/shm_source.hpp"

#include <chrono>
#include <cstring>
#include <thread>

#include "common/clock.hpp"

namespace vvs::capture {

ShmSource::ShmSource(const std::string& name, int width, int height, int stale_timeout_ms)
    : name_(proto::normalize_shm_name(name)),
      width_(width),
      height_(height),
      stale_timeout_ms_(stale_timeout_ms) {}

std::string ShmSource::describe() const {
  return "shared-memory frames " + name_;
}

bool ShmSource::try_open(int timeout_ms) {
  // Waits up to timeout_ms for a writer (teach reads once, and the writer may be starting).
  const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
  for (;;) {
    try {
      reader_.emplace(proto::ShmFrameReader::open(name_, {stale_timeout_ms_}));
      break;
    } catch (const proto::ShmOpenError& e) {
      if (e.reason() == proto::ShmOpenError::Reason::incompatible) {
        error_ = e.what();
        return false;
      }
      if (monotonic_ns() >= deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeout_ms, 20)));
    }
  }
  if (closed_session_ != 0 && reader_->session_id() == closed_session_) {
    reader_.reset();  // the closed writer's object, not yet unlinked
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeout_ms, 20)));
    return false;
  }
  if (reader_->width() != width_ || reader_->height() != height_) {
    error_ = name_ + ": frames are " + std::to_string(reader_->width()) + "x" +
             std::to_string(reader_->height()) + ", the calibration is " + std::to_string(width_) +
             "x" + std::to_string(height_);
    reader_.reset();
    return false;
  }
  reader_->prepare(frame_);
  closed_session_ = 0;
  return true;
}

ReadStatus ShmSource::read(StereoFrame& out, int timeout_ms) {
  if (!error_.empty()) return ReadStatus::failed;
  if (!reader_ && !try_open(timeout_ms)) {
    if (!error_.empty()) return ReadStatus::failed;
    if (closed_session_ != 0 && monotonic_ns() - closed_at_ns_ > kRestartGraceNs)
      return ReadStatus::end;
    return ReadStatus::timeout;
  }
  switch (reader_->wait_next(timeout_ms, frame_)) {
    case proto::ShmReadStatus::frame:
      break;
    case proto::ShmReadStatus::timeout:
      return ReadStatus::timeout;
    case proto::ShmReadStatus::writer_stale:
      // Killed: the camera is lost for now (the reader answers at once, so wait
      // here rather than spin). A new writer flags this object replaced, which
      // a later read sees as writer_closed.
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeout_ms, 20)));
      return ReadStatus::timeout;
    case proto::ShmReadStatus::writer_closed:
      // Replaced by a new writer (the next reads open it), or ended (they end).
      closed_session_ = reader_->session_id();
      closed_at_ns_ = monotonic_ns();
      reader_.reset();
      return ReadStatus::timeout;
  }
  counters_.missed += frame_.missed;
  out.left.create(height_, width_, CV_8UC1);
  out.right.create(height_, width_, CV_8UC1);
  for (int r = 0; r < height_; ++r) {
    const auto row = static_cast<std::size_t>(r) * frame_.stride;
    std::memcpy(out.left.ptr(r), frame_.left() + row, static_cast<std::size_t>(width_));
    std::memcpy(out.right.ptr(r), frame_.right() + row, static_cast<std::size_t>(width_));
  }
  out.left_time_ns = frame_.capture_ns[0];
  out.right_time_ns = frame_.capture_ns[1];
  out.index = frame_.index;
  out.sequence_frame = static_cast<int>(frame_.index);  // joins the writer's ground-truth log
  ++counters_.pairs;
  return ReadStatus::frame;
}

}  // namespace vvs::capture
