#include "host/capture/video_capture_source.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "common/clock.hpp"

namespace vvs::capture {

namespace {
const char* kName[2] = {"left", "right"};

void open_stream(cv::VideoCapture& cap, const std::string& spec, const VideoSourceOptions& o) {
  bool ok = false;
  if (is_live_device(spec)) {
    // A number is a V4L2 index; a path under /dev is opened by name.
    ok = spec[0] == '/' ? cap.open(spec, cv::CAP_V4L2) : cap.open(std::stoi(spec), cv::CAP_V4L2);
    if (ok) {
      cap.set(cv::CAP_PROP_FRAME_WIDTH, o.width);
      cap.set(cv::CAP_PROP_FRAME_HEIGHT, o.height);
      cap.set(cv::CAP_PROP_FPS, o.fps);
    }
  } else {
    const bool pattern = spec.find('%') != std::string::npos;
    ok = cap.open(spec, pattern ? cv::CAP_IMAGES : cv::CAP_ANY);
  }
  if (!ok || !cap.isOpened()) throw std::runtime_error("cannot open camera stream '" + spec + "'");
}
}  // namespace

VideoCaptureSource::VideoCaptureSource(const VideoSourceOptions& options)
    : options_(options), live_(is_live_device(options.left)), pairer_(options.max_skew_ns) {
  if (is_live_device(options.right) != live_)
    throw std::runtime_error("cameras '" + options.left + "' and '" + options.right +
                             "': both must be live devices, or both recorded");
  if (options.width <= 0 || options.height <= 0 || !(options.fps > 0))
    throw std::invalid_argument("VideoCaptureSource: size and fps must be positive");
  open_stream(capture_[0], options.left, options);
  open_stream(capture_[1], options.right, options);
  if (live_)
    for (int c = 0; c < 2; ++c) threads_[c] = std::thread([this, c] { grab_loop(c); });
}

VideoCaptureSource::~VideoCaptureSource() {
  stop_ = true;
  for (auto& t : threads_)
    if (t.joinable()) t.join();
}

std::string VideoCaptureSource::describe() const {
  return std::string(live_ ? "V4L2 devices " : "recorded streams ") + options_.left + " + " +
         options_.right;
}

void VideoCaptureSource::fail(const std::string& why) {
  std::lock_guard lock(mutex_);
  if (error_.empty()) error_ = why;
  ready_.notify_all();
}

bool VideoCaptureSource::to_grey(int camera, const cv::Mat& in, cv::Mat& out) {
  if (in.cols != options_.width || in.rows != options_.height) {
    fail(std::string(kName[camera]) + " camera: frame is " + std::to_string(in.cols) + "x" +
         std::to_string(in.rows) + ", the calibration is " + std::to_string(options_.width) + "x" +
         std::to_string(options_.height));
    return false;
  }
  if (in.channels() == 3) {
    cv::cvtColor(in, out, cv::COLOR_BGR2GRAY);
  } else if (in.channels() == 4) {
    cv::cvtColor(in, out, cv::COLOR_BGRA2GRAY);
  } else {
    in.copyTo(out);
  }
  if (out.depth() != CV_8U || out.channels() != 1) {
    fail(std::string(kName[camera]) + " camera: frames are not 8-bit grey, BGR or BGRA (" +
         std::to_string(in.channels()) + " channels)");
    return false;
  }
  return true;
}

void VideoCaptureSource::grab_loop(int camera) {
  try {
    grab_frames(camera);
  } catch (const std::exception& e) {  // OpenCV throws cv::Exception
    fail(std::string(kName[camera]) + " camera: " + e.what());
  }
}

void VideoCaptureSource::grab_frames(int camera) {
  auto& cap = capture_[camera];
  while (!stop_) {
    if (!cap.grab()) {
      fail(std::string(kName[camera]) + " camera '" +
           (camera == 0 ? options_.left : options_.right) + "' stopped delivering frames");
      return;
    }
    const std::int64_t stamp = wall_time_ns();  // as close to the exposure as V4L2 lets us
    if (!cap.retrieve(raw_[camera])) continue;
    cv::Mat grey;  // a fresh buffer: the pairer and the reader hold on to it
    if (!to_grey(camera, raw_[camera], grey)) return;
    std::lock_guard lock(mutex_);
    pairer_.push(camera, std::move(grey), stamp);
    StereoFrame pair;
    while (pairer_.pop(pair)) {
      if (has_newest_) ++counters_.dropped_stale;
      newest_ = std::move(pair);
      has_newest_ = true;
    }
    ready_.notify_all();
  }
}

ReadStatus VideoCaptureSource::read(StereoFrame& out, int timeout_ms) {
  if (live_) {
    std::unique_lock lock(mutex_);
    ready_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                    [&] { return has_newest_ || !error_.empty(); });
    if (has_newest_) {
      out = std::move(newest_);
      has_newest_ = false;
      ++counters_.pairs;
      return ReadStatus::frame;
    }
    return error_.empty() ? ReadStatus::timeout : ReadStatus::failed;
  }
  {
    std::lock_guard lock(mutex_);
    if (!error_.empty()) return ReadStatus::failed;
  }
  if (start_mono_ns_ == 0) {
    start_mono_ns_ = monotonic_ns();
    start_wall_ns_ = wall_time_ns();
  }
  const auto offset_ns =
      static_cast<std::int64_t>(static_cast<double>(frame_) / options_.fps * 1e9);
  if (options_.realtime) {
    const std::int64_t wait = start_mono_ns_ + offset_ns - monotonic_ns();
    if (wait > static_cast<std::int64_t>(timeout_ms) * 1'000'000) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
      return ReadStatus::timeout;
    }
    if (wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
  }
  const bool got_left = capture_[0].read(raw_[0]);
  const bool got_right = capture_[1].read(raw_[1]);
  if (!got_left && !got_right) return ReadStatus::end;
  if (got_left != got_right) {
    fail(std::string("the ") + (got_left ? "right" : "left") + " stream ended at frame " +
         std::to_string(frame_) + " while the other goes on");
    return ReadStatus::failed;
  }
  if (!to_grey(0, raw_[0], out.left) || !to_grey(1, raw_[1], out.right)) return ReadStatus::failed;
  out.left_time_ns = out.right_time_ns = start_wall_ns_ + offset_ns;
  out.sequence_frame = static_cast<int>(frame_++);
  std::lock_guard lock(mutex_);
  out.index = ++counters_.pairs;
  return ReadStatus::frame;
}

SourceCounters VideoCaptureSource::counters() const {
  std::lock_guard lock(mutex_);
  SourceCounters c = counters_;
  c.dropped_skew = pairer_.dropped_skew();
  return c;
}

std::string VideoCaptureSource::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

}  // namespace vvs::capture
