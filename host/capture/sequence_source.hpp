#pragma once
// A recorded synthetic sequence (docs/sequences.md) as a camera: frames in
// order, at the sequence's own frame times (realtime) or as fast as they are
// read (free-running, for benchmarks). Capture times are CLOCK_REALTIME: the
// moment the source started plus the frame's time in the sequence (realtime),
// or the moment of the read (free-running). StereoFrame::sequence_frame names
// the frame, so the caller can look up its ground truth.

#include <filesystem>
#include <memory>
#include <string>

#include "host/capture/camera_source.hpp"
#include "host/capture/sequence.hpp"

namespace vvs::capture {

struct SequenceSourceOptions {
  std::filesystem::path dir;
  bool realtime = true;  // pace at the sequence's frame times
  int first = 0;         // first frame delivered
  int frames = 0;        // how many (0: to the end)
};

class SequenceSource final : public CameraSource {
 public:
  explicit SequenceSource(const SequenceSourceOptions& options);  // throws SequenceError
  std::string describe() const override;
  ReadStatus read(StereoFrame& out, int timeout_ms) override;
  SourceCounters counters() const override { return counters_; }
  std::string error() const override { return error_; }
  const capture::SequenceReader& sequence() const { return reader_; }

 private:
  SequenceSourceOptions options_;
  capture::SequenceReader reader_;
  int next_, last_;
  double first_time_s_ = 0;
  std::int64_t start_wall_ns_ = 0, start_mono_ns_ = 0;
  SourceCounters counters_;
  std::string error_;
};

}  // namespace vvs::capture
