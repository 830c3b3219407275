#pragma once
// Synthetic stereo sequences on the renderer: the paper's rig looking at the
// plug and jack, or at the CD, moved along a scripted motion (motion.hpp) in
// front of a textured background, with per-camera Gaussian noise, an optional
// illumination change (gain 1 -> 0.7 and bias +8 grey levels over the middle
// third), an optional occluding bar sweeping across the moving part, and
// optional blur; every pixel is the area average of supersample² renders
// (a sensor integrates over its pixel). Deterministic for a seed. Ground truth is the pose each
// part was rendered at.
//
// Thread rule: the GlContext's owner only (it renders). Set-up throws.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "host/capture/sequence.hpp"
#include "host/render/part_renderer.hpp"

namespace vvs::synth {

struct GeneratorSpec {
  std::filesystem::path calibration;  // OpenCV FileStorage stereo calibration
  std::filesystem::path parts_dir;    // where plug.yaml, jack.yaml, cd.yaml are
  std::string scene = "cd";           // cd | plug-jack
  std::string motion = "table2";      // motion.hpp presets
  int frames = 0;                     // 0: the motion's whole duration at `fps`
  double fps = 100;
  double noise_left = 2, noise_right = 2;  // σ, grey levels
  bool illumination_change = false;
  bool occlusion = false;
  bool background = true;
  double blur_sigma = 0;  // px; 0 = none
  // Each pixel integrates supersample² point samples (INTER_AREA), as a sensor
  // pixel integrates light: band-limited images, not aliased point samples.
  int supersample = 3;
  std::uint64_t seed = 1;
  // Lighting (light direction in the left camera's frame) and uniform-colour
  // parts: by default the estimators' own model (a headlight, textured).
  render::Shading shading;
  bool untextured = false;
};

struct StereoFrame {
  capture::FrameTruth truth;
  cv::Mat left, right;  // CV_8UC1
};

class Generator {
 public:
  Generator(render::GlContext& context, const GeneratorSpec& spec);  // throws
  ~Generator();
  const capture::SequenceInfo& info() const { return info_; }
  const camera::StereoCalibration& rig() const { return rig_; }
  // Renders frame k (0 .. frames-1).
  void frame(int k, StereoFrame& out);
  // The ground truth alone (no rendering).
  capture::FrameTruth truth(int k) const;

 private:
  struct Impl;
  GeneratorSpec spec_;
  capture::SequenceInfo info_;
  camera::StereoCalibration rig_;
  std::unique_ptr<Impl> impl_;
};

// Writes the whole sequence (format: sequence.hpp); `progress(k, n)` per frame.
void write_sequence(render::GlContext& context, const GeneratorSpec& spec,
                    const std::filesystem::path& dir,
                    const std::function<void(int, int)>& progress = {});

}  // namespace vvs::synth
