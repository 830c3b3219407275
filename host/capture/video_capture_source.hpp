#pragma once
// Two OpenCV VideoCapture streams as a stereo camera: V4L2 devices ("0",
// "/dev/video2"), video files, or image sequences ("left/%06d.png", OpenCV's
// printf-style pattern).
//
// Live devices are each read by their own thread, stamped when the frame is
// grabbed, and paired by StereoPairer (frames further apart than max_skew are
// dropped and counted; a pair nobody read before the next one is overtaken
// and counted). Recorded streams are read in lockstep by read() itself and
// stamped with their frame number over `fps` (paced at that rate when
// `realtime`). Colour frames are converted to grey; a frame of the wrong size
// fails the source, naming the stream and both sizes.

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <opencv2/videoio.hpp>

#include "host/capture/camera_source.hpp"
#include "host/capture/device_name.hpp"
#include "host/capture/stereo_pairer.hpp"

namespace vvs::capture {

struct VideoSourceOptions {
  std::string left, right;    // device number, /dev/videoN, file, or printf pattern
  int width = 0, height = 0;  // the calibration's size (frames must match)
  double fps = 25;            // recorded streams: frame times; live: asked of the device
  bool realtime = true;       // recorded streams: pace at fps
  std::int64_t max_skew_ns = 5'000'000;
};

class VideoCaptureSource final : public CameraSource {
 public:
  explicit VideoCaptureSource(const VideoSourceOptions& options);  // throws std::runtime_error
  ~VideoCaptureSource() override;
  std::string describe() const override;
  ReadStatus read(StereoFrame& out, int timeout_ms) override;
  SourceCounters counters() const override;
  std::string error() const override;

 private:
  void grab_loop(int camera);  // the thread: grab_frames, failing the source on a throw
  void grab_frames(int camera);
  bool to_grey(int camera, const cv::Mat& in, cv::Mat& out);  // false: failed (error set)
  void fail(const std::string& why);

  VideoSourceOptions options_;
  bool live_;
  cv::VideoCapture capture_[2];
  cv::Mat raw_[2];
  // Recorded streams.
  std::uint64_t frame_ = 0;
  std::int64_t start_wall_ns_ = 0, start_mono_ns_ = 0;
  // Live devices: the grab threads hand frames over under the lock.
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  StereoPairer pairer_;
  StereoFrame newest_;
  bool has_newest_ = false;
  SourceCounters counters_;
  std::string error_;
  std::atomic<bool> stop_{false};
  std::thread threads_[2];
};

}  // namespace vvs::capture
