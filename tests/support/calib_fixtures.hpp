#pragma once
// Ground truth shared by the calibration tests: the paper's rig (its K, R, T
// from hw/models/cameras/paper-stereo.yaml) given some lens distortion, and renderers
// for it, made once per process (their ray tables take about a second each).

#include <map>
#include <memory>
#include <string>
#include <utility>

#include "host/calib/board.hpp"
#include "host/calib/board_renderer.hpp"
#include "host/camera/stereo_calibration.hpp"

namespace vvs::calib::test {

inline const camera::StereoCalibration& truth_rig() {
  static const camera::StereoCalibration rig = [] {
    auto r = camera::load_stereo_calibration(VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml");
    // Barrel distortion of an ordinary lens, a little different in each camera.
    r.left.distortion = {-0.1, 0.03, 0.0005, -0.0004, 0};
    r.right.distortion = {-0.08, 0.02, -0.0003, 0.0002, 0};
    return r;
  }();
  return rig;
}

// The renderer of `spec` for the left (or right) camera of truth_rig().
inline const BoardRenderer& renderer(const std::string& spec, bool left) {
  static std::map<std::pair<std::string, bool>, std::unique_ptr<BoardRenderer>> cache;
  auto& r = cache[{spec, left}];
  if (!r)
    r = std::make_unique<BoardRenderer>(parse_board(spec),
                                        left ? truth_rig().left : truth_rig().right);
  return *r;
}

}  // namespace vvs::calib::test
