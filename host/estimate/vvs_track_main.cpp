// vvs-track: runs a stereo pose estimator over a sequence (docs/sequences.md)
// and prints per-frame poses, the error against ground truth when there is
// one, iterations, renders and time, then a summary per part.
//   vvs-track --sequence /tmp/cd-table2 --method ours --out /tmp/ours.csv
// Each part starts from its ground-truth pose in the first frame (or off it by
// --perturb mm deg, in a fixed mixed direction).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "host/capture/sequence.hpp"
#include "host/estimate/estimator_config.hpp"
#include "host/estimate/track_report.hpp"

int main(int argc, char** argv) {
  CLI::App app{"vvs-track: stereo pose estimation over an image sequence"};
  std::string sequence, method = "ours", out_file, platform = "auto";
  int frames = 0, first = 0;
  bool quiet = false;
  std::vector<std::string> settings;
  std::vector<double> perturb;
  app.add_option("--sequence", sequence, "sequence folder (vvs-synth writes them)")->required();
  app.add_option("--method", method, "ours | paper-wls | paper-hybrid | paper-hybrid-lsq");
  app.add_option("--frames", frames, "frames to run (0: all)")->check(CLI::NonNegativeNumber);
  app.add_option("--first", first, "first frame")->check(CLI::NonNegativeNumber);
  app.add_option("--out", out_file, "per-frame CSV (track_report.hpp's columns)");
  app.add_flag("--quiet", quiet, "only the summary");
  app.add_option("--perturb", perturb,
                 "start every part this far off its first ground-truth pose: mm deg")
      ->expected(2);
  app.add_option("--set", settings, "method setting key=value (repeatable), e.g. levels=2");
  app.add_option("--platform", platform, "EGL platform: auto | device | surfaceless");
  CLI11_PARSE(app, argc, argv);
  try {
    const vvs::capture::SequenceReader seq(sequence);
    std::vector<vvs::parts::Mesh> meshes;
    for (const auto& p : seq.info().parts)
      meshes.push_back(vvs::parts::load_part(p.description).mesh);
    vvs::render::GlContextOptions options;
    options.platform = vvs::render::parse_egl_platform(platform);
    vvs::render::GlContext ctx{options};
    auto estimator = vvs::estimate::make_estimator(
        vvs::estimate::estimator_config(method, settings), ctx, seq.rig(), meshes);
    vvs::capture::FrameTruth truth;
    if (!seq.truth(first, truth))
      throw std::runtime_error("frame " + std::to_string(first) +
                               " has no ground truth to start from");
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      Eigen::Isometry3d x = truth.camera_T_part[i];
      if (!perturb.empty()) {  // a fixed, mixed direction (as the tests use)
        x.translation() += Eigen::Vector3d(0.6, -0.48, 0.64).normalized() * perturb[0] * 1e-3;
        x.linear() = Eigen::AngleAxisd(perturb[1] * std::numbers::pi / 180,
                                       Eigen::Vector3d(-0.3, 0.8, 0.52).normalized()) *
                     x.linear();
      }
      estimator->start(static_cast<int>(i), x);
    }
    const int last = frames > 0 ? std::min(seq.frames(), first + frames) : seq.frames();
    std::vector<vvs::estimate::ErrorStats> stats(meshes.size());
    std::vector<double> times_ms;
    std::string csv = vvs::estimate::track_csv_header();
    cv::Mat left, right;
    std::vector<vvs::estimate::PartEstimate> est;
    std::vector<int> iterations(meshes.size(), 0), renders(meshes.size(), 0);
    for (int k = first + 1; k < last; ++k) {  // the first frame gave the start
      seq.images(k, left, right);
      const auto t0 = std::chrono::steady_clock::now();
      estimator->track(left, right, est);
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      times_ms.push_back(ms);
      const bool has_truth = seq.truth(k, truth);
      for (std::size_t i = 0; i < est.size(); ++i) {
        vvs::estimate::PoseError err;
        if (has_truth) {
          err = vvs::estimate::pose_error(est[i].camera_T_part, truth.camera_T_part[i]);
          if (est[i].tracked) {
            stats[i].add(err);
          } else {
            stats[i].add_lost();
          }
        }
        iterations[i] += est[i].iterations;
        renders[i] += est[i].renders;
        const std::string line = vvs::estimate::track_csv_line(
            k, seq.info().parts[i].name, est[i].camera_T_part, est[i].tracked, est[i].iterations,
            est[i].renders, ms, has_truth ? &err : nullptr);
        csv += line;
        if (!quiet) std::fputs(line.c_str(), stdout);
      }
    }
    if (!out_file.empty()) {
      std::ofstream f(out_file);
      f << csv;
      if (!f) throw std::runtime_error("cannot write " + out_file);
    }
    std::vector<double> sorted = times_ms;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted.empty() ? 0 : sorted[sorted.size() / 2];
    const double p99 = sorted.empty() ? 0 : sorted[sorted.size() * 99 / 100];
    const auto n = static_cast<double>(std::max<std::size_t>(1, times_ms.size()));
    for (std::size_t i = 0; i < stats.size(); ++i)
      std::printf("%s %s: %s; %.1f iterations, %.2f renders per frame\n", method.c_str(),
                  seq.info().parts[i].name.c_str(), stats[i].summary().c_str(), iterations[i] / n,
                  renders[i] / n);
    std::printf("%s: %zu stereo frames, median %.3f ms, p99 %.3f ms per stereo frame (%s)\n",
                method.c_str(), times_ms.size(), median, p99, ctx.info().gl_renderer.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vvs-track: %s\n", e.what());
    return 1;
  }
  return 0;
}
