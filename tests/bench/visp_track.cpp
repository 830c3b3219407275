// visp_track: the external peer of the tracking benchmarks. ViSP
// 3.5's model-based stereo tracker (vpMbGenericTracker, moving edges + KLT
// on both cameras) over one of our synthetic stereo sequences
// (docs/sequences.md), writing the same per-frame CSV as our trackers
// (host/estimate/track_report.hpp), so that both land in one table.
//
//   visp_track --sequence DIR [--part NAME] [--frames N] [--features edge|edge+klt] [--out
//   results.csv]
//
// Per part: one tracker with the part's models/<part>.cao for both cameras,
// the rig's pinhole intrinsics (the images are rendered without distortion)
// and the right camera placed by right_T_left, initialised from the ground
// truth of frame 0, then track() on every stereo frame, frame 0 included.
// Times are the track() call alone (steady_clock). A frame where ViSP throws
// is lost: the last good pose is reported (tracked = 0, with its error) and
// the tracker is re-initialised from it on that frame's images.
//
// Conventions: ViSP's cMo maps object coordinates into the camera frame, which
// is our camera_T_part; both in metres. ViSP's camera transformation matrix of
// "Camera2" is c2Mc1, from the reference (left) camera frame into the right
// one: our right_T_left (OpenCV's R, T). Pixel coordinates are OpenCV's in both.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpException.h>
#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpImage.h>
#include <visp3/klt/vpKltOpencv.h>
#include <visp3/mbt/vpMbGenericTracker.h>
#include <visp3/me/vpMe.h>

#include "host/capture/sequence.hpp"
#include "host/estimate/track_report.hpp"

namespace {

vpHomogeneousMatrix to_visp(const Eigen::Isometry3d& t) {
  vpHomogeneousMatrix m;
  for (unsigned r = 0; r < 3; ++r) {
    for (unsigned c = 0; c < 3; ++c) m[r][c] = t.linear()(r, c);
    m[r][3] = t.translation()(r);
  }
  return m;
}

Eigen::Isometry3d from_visp(const vpHomogeneousMatrix& m) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (unsigned r = 0; r < 3; ++r) {
    for (unsigned c = 0; c < 3; ++c) t.linear()(r, c) = m[r][c];
    t.translation()(r) = m[r][3];
  }
  // ViSP keeps its rotation orthonormal to about 1e-15; normalising the copy
  // keeps the quaternion and the error exact all the same.
  t.linear() = Eigen::Quaterniond(t.linear()).normalized().toRotationMatrix();
  return t;
}

void to_visp(const cv::Mat& grey, vpImage<unsigned char>& out) {
  out.resize(static_cast<unsigned>(grey.rows), static_cast<unsigned>(grey.cols));
  for (int r = 0; r < grey.rows; ++r)
    std::memcpy(out[static_cast<unsigned>(r)], grey.ptr<unsigned char>(r),
                static_cast<std::size_t>(grey.cols));
}

vpCameraParameters to_visp(const vvs::camera::Intrinsics& k) {
  vpCameraParameters cam;
  cam.initPersProjWithoutDistortion(k.fx, k.fy, k.cx, k.cy);
  return cam;
}

// Settings for 640x480 images of small textured parts at 0.47 to 0.55 m: the
// plug's faces are 8-35 px across, the jack's 9-65 px, the CD 175 px; at 100
// frames/s Table II moves them at most 0.6 px per frame, table2-fast 2.3 px.
// Chosen by sweeping the plug-jack static and CD table2 sequences (noise
// σ = 2, supersampled renders); the figures are in docs/benchmarks.md.
void configure(vpMbGenericTracker& t, const vvs::camera::StereoCalibration& rig, bool klt_on) {
  t.setCameraParameters(to_visp(rig.left), to_visp(rig.right));
  std::map<std::string, vpHomogeneousMatrix> c_M_cref;
  c_M_cref["Camera1"] = vpHomogeneousMatrix();  // the reference camera: left
  c_M_cref["Camera2"] = to_visp(rig.right_T_left);
  t.setCameraTransformationMatrix(c_M_cref);

  vpMe me;
  // 5x5 oriented derivative masks, one per degree.
  me.setMaskSize(5);
  me.setMaskNumber(180);
  // Search ±4 px along the edge normal: the fastest preset's motion per frame
  // with margin, and short of the neighbouring edges on the plug's faces.
  me.setRange(4);
  // Likelihood threshold on ViSP 3.5's raw mask response (masks of ±100 per
  // cell, 10 cells a side for 5x5): 10000 is a step of about 5 grey levels,
  // above what noise σ = 2 makes (about 900, one σ) and below the parts'
  // outlines against the background (30-60 levels). 2000 did as well on these
  // sequences; 20000 loses the weaker face-to-face edges (CD 0.27 0.30 0.98 mm
  // off instead of 0.12 0.21 0.80).
  me.setThreshold(10000);
  // The contrast of a site may change by ±50 % between frames.
  me.setMu1(0.5);
  me.setMu2(0.5);
  // A site every 3 px: 3 to 20 on a plug or jack edge, one or two on each of
  // the CD's 96 outline segments (5-6 px); 5 px cut the CD's time by a third
  // but made its errors larger.
  me.setSampleStep(3);
  me.setStrip(2);
  t.setMovingEdge(me);

  vpKltOpencv klt;
  // Up to 300 Harris corners per camera, quality 0.001 and 3 px apart: the
  // parts' faces are small, and the more corners the less each one's noise
  // counts (with quality 0.01, 5 px apart and ViSP's 5 px mask border the
  // static plug was 0.12 0.38 0.79 mm off instead of 0.05 0.08 0.18).
  klt.setMaxFeatures(300);
  klt.setQuality(0.001);
  klt.setMinDistance(3);
  klt.setHarrisFreeParameter(0.01);
  klt.setBlockSize(3);
  // 9x9 windows: at noise σ = 2 a 5x5 window's flow wanders (KLT tracks frame
  // to frame, so that wander accumulates: the CD 0.96 mm off in depth instead
  // of 0.80); 13x13 did about as well as 9x9.
  klt.setWindowSize(9);
  klt.setPyramidLevels(3);
  if (klt_on) t.setKltOpencv(klt);
  // Corners are taken up to 1 px from a face's outline (ViSP's default 5 px
  // empties the plug's smaller faces); the few that straddle the background
  // are the robust estimator's to drop.
  if (klt_on) t.setKltMaskBorder(1);

  // ViSP 3.5 finds moving edges at whole-pixel steps along the normal (no
  // sub-pixel fit): each site is off by up to ±0.5 px, which on parts 40-70 px
  // wide is worth about a millimetre in depth (static jack, edges alone: 1.07
  // mm in z, though the renders' outlines lie within 0.1 px of the model;
  // edges and KLT at equal weights: 0.40 mm; edges weighted 0.3: 0.02 mm).
  // KLT's sub-pixel flow carries the precision; the edges hold the outline
  // against KLT's drift (whole Table II path, CD: KLT alone ends up to 5.5 mm
  // off in depth, with the edges at 0.3 at most 1.4 mm).
  std::map<vpMbGenericTracker::vpTrackerType, double> factors;
  factors[vpMbGenericTracker::EDGE_TRACKER] = 0.3;
  factors[vpMbGenericTracker::KLT_TRACKER] = 1.0;
  if (klt_on) t.setFeatureFactors(factors);

  // Faces enter the visible set at 70 deg from facing the camera and leave at
  // 80 deg: grazing faces give unreliable edges and no usable KLT.
  t.setAngleAppear(vpMath::rad(70));
  t.setAngleDisappear(vpMath::rad(80));
  t.setNearClippingDistance(0.1);
  t.setFarClippingDistance(2.0);
  t.setClipping(vpPolygon3D::NEAR_CLIPPING | vpPolygon3D::FAR_CLIPPING | vpPolygon3D::FOV_CLIPPING);
  // No scan-line visibility test: it would hide the jack's socket floor edges
  // behind its top face, but it made the errors no smaller and every frame
  // 2.5 times slower (jack 2.2 -> 5.6 ms, CD 17 -> 45 ms); the robust
  // estimator drops those few hidden sites.
  t.setScanLineVisibilityTest(false);
  t.setMaxIter(30);
  t.setLambda(1.0);
}

// ViSP's .cao reader prints what it reads to std::cout, verbose or not.
class QuietCout {
 public:
  QuietCout() : old_(std::cout.rdbuf(sink_.rdbuf())) {}
  ~QuietCout() { std::cout.rdbuf(old_); }
  QuietCout(const QuietCout&) = delete;
  QuietCout& operator=(const QuietCout&) = delete;

 private:
  std::ostringstream sink_;
  std::streambuf* old_;
};

// The faces the .cao names hole* (host/synth/cao_writer.hpp).
std::vector<std::string> hole_faces(const std::filesystem::path& cao) {
  std::ifstream in(cao);
  std::vector<std::string> names;
  std::string word;
  while (in >> word)
    if (word.rfind("name=hole", 0) == 0) names.push_back(word.substr(5));
  return names;
}

struct PartRun {
  std::string name;
  std::size_t index = 0;  // in FrameTruth::camera_T_part
  std::unique_ptr<vpMbGenericTracker> tracker;
  vpHomogeneousMatrix last_good;  // left camera
  vvs::estimate::ErrorStats stats;
  std::vector<double> times_ms;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"visp_track: ViSP 3.5's model-based stereo tracker over a synthetic sequence"};
  std::filesystem::path dir, out;
  std::string only;
  int frames = 0;
  std::string features = "edge+klt";
  app.add_option("--sequence", dir, "sequence folder (docs/sequences.md)")->required();
  app.add_option("--features", features, "edge | edge+klt (moving edges, and KLT corners)")
      ->check(CLI::IsMember({"edge", "edge+klt"}));
  app.add_option("--part", only, "track this part only (default: every part)");
  app.add_option("--frames", frames, "frames to track (default: all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--out", out, "per-frame CSV (host/estimate/track_report.hpp)");
  CLI11_PARSE(app, argc, argv);

  try {
    const vvs::capture::SequenceReader seq(dir);
    const int n = frames > 0 ? std::min(frames, seq.frames()) : seq.frames();
    std::vector<PartRun> runs;
    for (const auto& p : seq.info().parts) {
      if (!only.empty() && p.name != only) continue;
      PartRun r;
      r.name = p.name;
      r.index = static_cast<std::size_t>(seq.part_index(p.name));
      const bool klt_on = features == "edge+klt";
      r.tracker = std::make_unique<vpMbGenericTracker>(
          2, klt_on ? vpMbGenericTracker::EDGE_TRACKER | vpMbGenericTracker::KLT_TRACKER
                    : static_cast<int>(vpMbGenericTracker::EDGE_TRACKER));
      configure(*r.tracker, seq.rig(), klt_on);
      const auto model = dir / "models" / (p.name + ".cao");
      {
        QuietCout quiet;
        r.tracker->loadModel(model.string(), model.string());
      }
      // A hole in a face is a face of its own, for its edges (cao_writer.hpp);
      // what shows through it is not the part.
      if (klt_on)
        for (const auto& hole : hole_faces(model)) r.tracker->setUseKltTracking(hole, false);
      runs.push_back(std::move(r));
    }
    if (runs.empty()) {
      std::fprintf(stderr, "visp_track: no part '%s' in %s\n", only.c_str(), dir.c_str());
      return 2;
    }

    const vpHomogeneousMatrix right_M_left = to_visp(seq.rig().right_T_left);
    std::string csv = vvs::estimate::track_csv_header();
    cv::Mat left, right;
    vpImage<unsigned char> I1, I2;
    vvs::capture::FrameTruth truth;
    for (int k = 0; k < n; ++k) {
      seq.images(k, left, right);
      to_visp(left, I1);
      to_visp(right, I2);
      const bool has_truth = seq.truth(k, truth);
      for (auto& r : runs) {
        if (k == 0) {
          if (!has_truth) throw std::runtime_error("frame 0 has no ground truth to start from");
          r.last_good = to_visp(truth.camera_T_part[r.index]);
          r.tracker->initFromPose(I1, I2, r.last_good, right_M_left * r.last_good);
        }
        bool tracked = true;
        const auto t0 = std::chrono::steady_clock::now();
        try {
          r.tracker->track(I1, I2);
        } catch (const vpException&) {
          tracked = false;
        }
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        r.times_ms.push_back(ms);
        if (tracked) {
          vpHomogeneousMatrix c2Mo;
          r.tracker->getPose(r.last_good, c2Mo);
        } else {
          r.tracker->initFromPose(I1, I2, r.last_good, right_M_left * r.last_good);
        }
        const Eigen::Isometry3d pose = from_visp(r.last_good);
        vvs::estimate::PoseError e;
        if (has_truth) e = vvs::estimate::pose_error(pose, truth.camera_T_part[r.index]);
        if (!tracked)
          r.stats.add_lost();
        else if (has_truth)
          r.stats.add(e);
        csv += vvs::estimate::track_csv_line(k, r.name, pose, tracked, 0, 0, ms,
                                             has_truth ? &e : nullptr);
      }
    }

    // As vvs-track prints them (tests/bench/track_benchmark.sh reads these
    // lines): "<method> <part>: <summary>", then the time per stereo frame,
    // here per part and for all parts together (the sum of their track() calls).
    std::vector<double> all_ms(static_cast<std::size_t>(n), 0.0);
    for (const auto& r : runs) {
      std::printf("visp %s: %s; median %.2f ms per stereo frame\n", r.name.c_str(),
                  r.stats.summary().c_str(), median(r.times_ms));
      for (std::size_t k = 0; k < r.times_ms.size(); ++k) all_ms[k] += r.times_ms[k];
    }
    std::printf("visp: %d stereo frames, median %.3f ms per stereo frame (all parts)\n", n,
                median(all_ms));
    if (!out.empty()) {
      std::ofstream f(out);
      f << csv;
      if (!f) throw std::runtime_error("cannot write " + out.string());
    }
  } catch (const std::exception& e) {  // vpException is one
    std::fprintf(stderr, "visp_track: %s\n", e.what());
    return 1;
  }
  return 0;
}
