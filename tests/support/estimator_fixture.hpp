#pragma once
// Shared set-up of the estimator tests: a GL context, the paper's rig, and
// in-memory synthetic frames (no files) from the sequence generator.
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "host/estimate/estimator_config.hpp"
#include "host/estimate/track_report.hpp"
#include "host/synth/generator.hpp"

namespace vvs::estimate::testing {

inline synth::GeneratorSpec spec(const std::string& scene, const std::string& motion,
                                 double noise_left, double noise_right, int frames) {
  synth::GeneratorSpec s;
  s.calibration = VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml";
  s.parts_dir = VVS_SOURCE_DIR "/hw/models/parts";
  s.scene = scene;
  s.motion = motion;
  s.noise_left = noise_left;
  s.noise_right = noise_right;
  s.frames = frames;
  return s;
}

inline std::vector<parts::Mesh> meshes(const capture::SequenceInfo& info) {
  std::vector<parts::Mesh> m;
  for (const auto& p : info.parts) m.push_back(parts::load_part(p.description).mesh);
  return m;
}

// A pose `mm` millimetres and `deg` degrees off, in a fixed mixed direction.
inline Eigen::Isometry3d perturbed(const Eigen::Isometry3d& x, double mm, double deg) {
  Eigen::Isometry3d p = x;
  p.translation() += Eigen::Vector3d(0.6, -0.48, 0.64).normalized() * mm * 1e-3;
  p.linear() = Eigen::AngleAxisd(deg * M_PI / 180, Eigen::Vector3d(-0.3, 0.8, 0.52).normalized()) *
               p.linear();
  return p;
}

struct EstimatorTest : ::testing::Test {
  render::GlContext ctx{render::GlContextOptions{}};

  // Runs `method` over the generated sequence: every part starts at
  // start(its pose in frame 0), then per_frame(k, frame, estimates) sees
  // frames 1 .. n-1. Returns the estimator (for its name).
  template <class Start, class PerFrame>
  std::unique_ptr<StereoEstimator> run(const synth::GeneratorSpec& spec, const std::string& method,
                                       Start&& start, PerFrame&& per_frame,
                                       const std::vector<std::string>& settings = {}) {
    synth::Generator g(ctx, spec);
    auto est = make_estimator(estimator_config(method, settings), ctx, g.rig(), meshes(g.info()));
    synth::StereoFrame f;
    g.frame(0, f);
    for (std::size_t i = 0; i < f.truth.camera_T_part.size(); ++i)
      est->start(static_cast<int>(i), start(f.truth.camera_T_part[i]));
    std::vector<PartEstimate> out;
    for (int k = 1; k < g.info().frames; ++k) {
      g.frame(k, f);
      est->track(f.left, f.right, out);
      per_frame(k, g.info().frames, f, out);
    }
    return est;
  }
  template <class PerFrame>
  std::unique_ptr<StereoEstimator> run(const synth::GeneratorSpec& spec, const std::string& method,
                                       PerFrame&& per_frame) {
    return run(
        spec, method, [](const Eigen::Isometry3d& x) { return x; }, per_frame);
  }
};

}  // namespace vvs::estimate::testing
