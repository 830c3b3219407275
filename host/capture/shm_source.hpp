#pragma once
// The cell simulator's cameras (or any writer of proto/shm_frames.hpp)
// as a CameraSource. The writer may start after the vision server and may
// restart: until a writer is there, and while it is silent or stale, read()
// times out (the pipeline holds: camera lost); a writer that replaced the old
// one is reopened; a writer that closed, with no new one within kRestartGrace,
// ends the source (end). Only a new session counts: the closing writer's own
// object, still there until it is unlinked, is never read twice. A writer of
// another size than the calibration, or a foreign object, fails the source.

#include <optional>
#include <string>

#include "host/capture/camera_source.hpp"
#include "proto/shm_frames.hpp"

namespace vvs::capture {

class ShmSource final : public CameraSource {
 public:
  // `name` as normalize_shm_name() accepts it (throws std::invalid_argument).
  ShmSource(const std::string& name, int width, int height, int stale_timeout_ms = 1000);
  std::string describe() const override;
  ReadStatus read(StereoFrame& out, int timeout_ms) override;
  SourceCounters counters() const override { return counters_; }
  std::string error() const override { return error_; }

 private:
  // Opens the object if it is there; false (and sleeps up to timeout_ms) if not yet.
  bool try_open(int timeout_ms);

  static constexpr std::int64_t kRestartGraceNs = 200'000'000;

  std::string name_;
  int width_, height_, stale_timeout_ms_;
  std::optional<proto::ShmFrameReader> reader_;
  proto::ShmFrame frame_;
  std::uint64_t closed_session_ = 0;  // the session that closed (0: none)
  std::int64_t closed_at_ns_ = 0;
  SourceCounters counters_;
  std::string error_;
};

}  // namespace vvs::capture
