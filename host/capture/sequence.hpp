#pragma once
// Stereo image sequences with ground truth, as the generator writes them and
// vvs-track / the benchmarks read them (format: docs/sequences.md):
//   <dir>/sequence.yaml        what it shows (rig, parts, rate, noise, ...)
//   <dir>/rig.yaml             the stereo calibration (OpenCV FileStorage)
//   <dir>/left/NNNNNN.png      8-bit grey, one per frame (likewise right/)
//   <dir>/poses.csv            frame,time_s,part,x,y,z,qw,qx,qy,qz: each part in
//                              the LEFT camera's frame (camera_T_part), metres
// Set-up / I/O code (allocates, throws SequenceError naming file and line).

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "host/camera/stereo_calibration.hpp"

namespace vvs::capture {

class SequenceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SequencePart {
  std::string name;                   // as in poses.csv
  std::filesystem::path description;  // hw/models/parts/*.yaml
  std::string role;                   // "M" (held by the hand), "F" (free) or ""
};

struct SequenceInfo {
  std::string name;
  std::string motion;  // preset name, for reports
  double fps = 100;
  int frames = 0;
  double noise_left = 0, noise_right = 0;  // grey levels (σ)
  bool illumination_change = false, occlusion = false;
  std::vector<SequencePart> parts;
  std::filesystem::path calibration;  // absolute once read
};

// Ground truth of one frame: one pose per part of SequenceInfo::parts.
struct FrameTruth {
  int frame = 0;
  double time_s = 0;
  std::vector<Eigen::Isometry3d> camera_T_part;
};

class SequenceReader {
 public:
  explicit SequenceReader(const std::filesystem::path& dir);  // throws SequenceError
  const SequenceInfo& info() const { return info_; }
  const camera::StereoCalibration& rig() const { return rig_; }
  int frames() const { return info_.frames; }
  // The frame's grey images (throws SequenceError when a file is missing or broken).
  void images(int frame, cv::Mat& left, cv::Mat& right) const;
  // Ground truth, if poses.csv has the frame (else false).
  bool truth(int frame, FrameTruth& out) const;
  int part_index(const std::string& name) const;  // -1 if absent

 private:
  std::filesystem::path dir_;
  SequenceInfo info_;
  camera::StereoCalibration rig_;
  std::vector<FrameTruth> truth_;
};

std::filesystem::path frame_path(const std::filesystem::path& dir, const char* camera, int frame);
void write_sequence_yaml(const std::filesystem::path& dir, const SequenceInfo& info);
// One CSV line per part of `truth`.
std::string poses_csv_header();
std::string poses_csv_lines(const SequenceInfo& info, const FrameTruth& truth);

}  // namespace vvs::capture
