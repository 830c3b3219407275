#pragma once
// Whether a camera stream names a live device (stamped at grab, paired by
// time) rather than a recording: a V4L2 device number ("2") or any path under
// /dev ("/dev/video2", "/dev/v4l/by-id/..."). The configuration and the video
// source decide with this one test. Pure.

#include <algorithm>
#include <cctype>
#include <string_view>

namespace vvs::capture {

inline bool is_live_device(std::string_view spec) {
  if (spec.rfind("/dev/", 0) == 0) return true;
  return !spec.empty() && std::all_of(spec.begin(), spec.end(),
                                      [](unsigned char c) { return std::isdigit(c) != 0; });
}

}  // namespace vvs::capture
