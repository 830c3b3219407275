#pragma once
// Where the vision server's stereo pairs come from (docs/architecture.md
// "Interfaces worth keeping small"): V4L2 devices, video files and image
// sequences (OpenCV VideoCapture), the synthetic sequences of docs/sequences.md,
// and the cell simulator's shared-memory frames. Every source delivers pairs of
// 8-bit grey images with each camera's capture time; pairing by timestamp is
// StereoPairer's job, shared by the sources that capture the two cameras apart.
//
// Thread rule: one thread calls read() (the pipeline's capture thread); the
// constructor and describe() are set-up. read() reuses the frame's buffers once
// they have their size.

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace vvs::capture {

struct StereoFrame {
  cv::Mat left, right;                               // CV_8UC1
  std::int64_t left_time_ns = 0, right_time_ns = 0;  // capture, CLOCK_REALTIME
  std::uint64_t index = 0;                           // the source's pair counter
  // The source's own frame number, where it has one that ground truth refers to:
  // a recorded sequence's frame, the cell simulator's frame index; else -1.
  int sequence_frame = -1;
  // The pair's capture time: the later camera's (what the estimate can be as old as).
  std::int64_t capture_time_ns() const { return std::max(left_time_ns, right_time_ns); }
};

enum class ReadStatus {
  frame,    // `out` holds a new pair
  timeout,  // nothing within the timeout (a live camera may be slow or gone)
  end,      // a recorded source has no more frames
  failed,   // the source broke (error() says why); it will not deliver again
};

// Totals since the source opened.
struct SourceCounters {
  std::uint64_t pairs = 0;          // delivered
  std::uint64_t dropped_skew = 0;   // single frames without a partner within the skew
  std::uint64_t dropped_stale = 0;  // pairs overtaken by newer ones before anyone read them
  std::uint64_t missed = 0;         // frames the source itself reports lost (shared memory)
};

class CameraSource {
 public:
  virtual ~CameraSource() = default;
  virtual std::string describe() const = 0;
  // Waits up to timeout_ms for the next pair. Never throws for camera trouble:
  // failed with error() instead.
  virtual ReadStatus read(StereoFrame& out, int timeout_ms) = 0;
  virtual SourceCounters counters() const = 0;
  virtual std::string error() const { return {}; }
};

}  // namespace vvs::capture
