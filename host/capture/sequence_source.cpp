#include "host/capture/sequence_source.hpp"

#include <algorithm>
#include <cmath>
#include <thread>

#include "common/clock.hpp"

namespace vvs::capture {

namespace {
double frame_time_s(const capture::SequenceReader& r, int frame) {
  capture::FrameTruth t;
  return r.truth(frame, t) ? t.time_s : frame / r.info().fps;
}
}  // namespace

SequenceSource::SequenceSource(const SequenceSourceOptions& options)
    : options_(options), reader_(options.dir), next_(options.first) {
  if (options.first < 0 || options.first >= reader_.frames())
    throw capture::SequenceError(options.dir.string() + ": first frame " +
                                 std::to_string(options.first) + " is outside 0.." +
                                 std::to_string(reader_.frames() - 1));
  last_ = options.frames > 0 ? std::min(reader_.frames(), options.first + options.frames)
                             : reader_.frames();
  first_time_s_ = frame_time_s(reader_, options.first);
}

std::string SequenceSource::describe() const {
  return "sequence " + options_.dir.string() + " (frames " + std::to_string(options_.first) + ".." +
         std::to_string(last_ - 1) + ", " +
         (options_.realtime ? "at its frame rate" : "free-running") + ")";
}

ReadStatus SequenceSource::read(StereoFrame& out, int timeout_ms) {
  if (!error_.empty()) return ReadStatus::failed;
  if (next_ >= last_) return ReadStatus::end;
  if (start_mono_ns_ == 0) {
    start_mono_ns_ = monotonic_ns();
    start_wall_ns_ = wall_time_ns();
  }
  const std::int64_t offset_ns = std::llround((frame_time_s(reader_, next_) - first_time_s_) * 1e9);
  if (options_.realtime) {
    const std::int64_t due = start_mono_ns_ + offset_ns;
    const std::int64_t wait = due - monotonic_ns();
    if (wait > static_cast<std::int64_t>(timeout_ms) * 1'000'000) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
      return ReadStatus::timeout;
    }
    if (wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
  }
  try {
    reader_.images(next_, out.left, out.right);
  } catch (const std::exception& e) {
    error_ = e.what();
    return ReadStatus::failed;
  }
  out.left_time_ns = out.right_time_ns =
      options_.realtime ? start_wall_ns_ + offset_ns : wall_time_ns();
  out.sequence_frame = next_++;
  out.index = ++counters_.pairs;
  return ReadStatus::frame;
}

}  // namespace vvs::capture
