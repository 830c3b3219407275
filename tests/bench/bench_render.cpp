// PartRenderer throughput on this machine's GL (llvmpipe in CI; NVIDIA on the
// GPU PC): one render of the plug (intensity, depth, mask) plus the readback of
// all three, at 640x480 and in ROI windows around the part. The device is
// printed with the results (benchmark context "gl_renderer"). Wall time:
// llvmpipe renders on worker threads, so CPU time of this thread says little.
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "host/render/part_renderer.hpp"

namespace {

using namespace vvs;

struct Rig {
  render::GlContext ctx{render::GlContextOptions{}};
  camera::StereoCalibration cal =
      camera::load_stereo_calibration(VVS_SOURCE_DIR "/hw/cameras/paper-stereo.yaml");
  render::PartRenderer renderer{ctx, cal.left};
  int plug = renderer.add_part(parts::load_part(VVS_SOURCE_DIR "/hw/parts/plug.yaml").mesh);
  Eigen::Isometry3d pose = [] {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
    t.translation() = Eigen::Vector3d(0, 0, 0.5);
    return t;
  }();
};

Rig& rig() {
  static Rig r;  // one context for the whole run, on the benchmark thread
  return r;
}

void run(benchmark::State& state, int w, int h, bool readback) {
  Rig& r = rig();
  const render::Window win{320 - w / 2, 240 - h / 2, w, h};
  cv::Mat grey, depth, mask;
  for (auto _ : state) {
    r.renderer.render({{r.plug, r.pose}}, win);
    if (readback) {
      r.renderer.read_intensity(grey);
      r.renderer.read_depth(depth);
      r.renderer.read_mask(mask);
    } else {
      r.ctx.finish();
    }
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Render640x480(benchmark::State& s) {
  run(s, 640, 480, false);
}
void BM_Render640x480Readback(benchmark::State& s) {
  run(s, 640, 480, true);
}
void BM_RenderRoi160x120Readback(benchmark::State& s) {
  run(s, 160, 120, true);
}
void BM_RenderRoi80x60Readback(benchmark::State& s) {
  run(s, 80, 60, true);
}
BENCHMARK(BM_Render640x480)
    ->Repetitions(5)
    ->ReportAggregatesOnly()
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Render640x480Readback)
    ->Repetitions(5)
    ->ReportAggregatesOnly()
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderRoi160x120Readback)
    ->Repetitions(5)
    ->ReportAggregatesOnly()
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderRoi80x60Readback)
    ->Repetitions(5)
    ->ReportAggregatesOnly()
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::AddCustomContext("gl_renderer", rig().ctx.info().gl_renderer);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
