// PartRenderer throughput on this machine's GL (llvmpipe in CI; NVIDIA on the
// GPU PC): one render of the plug (intensity, depth, mask) plus the readback of
// all three, at 640x480 and in ROI windows around the part. The device is
// printed with the results (benchmark context "gl_renderer"). Wall time:
// llvmpipe renders on worker threads, so CPU time of this thread says little.
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "host/render/async_readback.hpp"
#include "host/render/normal_equations_kernel.hpp"
#include "host/render/ssd_kernel.hpp"

namespace {

using namespace vvs;

// Wall time (llvmpipe renders on worker threads), medians of `reps` runs, in µs.
#define VVS_RENDER_BENCHMARK(fn, reps)                                           \
  BENCHMARK(fn)->Repetitions(reps)->ReportAggregatesOnly()->UseRealTime()->Unit( \
      benchmark::kMicrosecond)

struct Rig {
  render::GlContext ctx{render::GlContextOptions{}};
  camera::StereoCalibration cal =
      camera::load_stereo_calibration(VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml");
  render::PartRenderer renderer{ctx, cal.left};
  int plug = renderer.add_part(parts::load_part(VVS_SOURCE_DIR "/hw/models/parts/plug.yaml").mesh);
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

// 16 poses of the plug in a 160x120 ROI: one instanced pass into 16 layers
// against 16 separate renders, each with the intensity readback of all 16.
void batch(benchmark::State& state, bool one_pass) {
  Rig& r = rig();
  const render::Window win{240, 180, 160, 120};
  std::vector<Eigen::Isometry3d> poses(16, r.pose);
  for (int k = 0; k < 16; ++k) poses[static_cast<std::size_t>(k)].translation().x() += 0.0005 * k;
  std::vector<cv::Mat> grey(16);
  for (auto _ : state) {
    if (one_pass) {
      r.renderer.render_batch(r.plug, poses, win);
      for (int k = 0; k < 16; ++k) r.renderer.read_intensity(grey[static_cast<std::size_t>(k)], k);
    } else {
      for (int k = 0; k < 16; ++k) {
        r.renderer.render({{r.plug, poses[static_cast<std::size_t>(k)]}}, win);
        r.renderer.read_intensity(grey[static_cast<std::size_t>(k)]);
      }
    }
  }
  state.SetItemsProcessed(16 * state.iterations());
}
void BM_Batch16OnePassRoi160x120(benchmark::State& s) {
  batch(s, true);
}
void BM_Batch16SeparateRoi160x120(benchmark::State& s) {
  batch(s, false);
}
VVS_RENDER_BENCHMARK(BM_Batch16OnePassRoi160x120, 5);
VVS_RENDER_BENCHMARK(BM_Batch16SeparateRoi160x120, 5);

// The SSD of 16 hypotheses against a camera image, ROI 160x120: render batch +
// GPU SSD (no image readback) against render batch + 16 readbacks + CPU SSD.
void ssd(benchmark::State& state, bool gpu, int n, int w, int h) {
  Rig& r = rig();
  static render::SsdKernel kernel(r.ctx, 640, 480);
  static render::GpuImage image(r.ctx, 640, 480);
  const render::Window win{320 - w / 2, 240 - h / 2, w, h};
  std::vector<Eigen::Isometry3d> poses(static_cast<std::size_t>(n), r.pose);
  for (int k = 0; k < n; ++k) poses[static_cast<std::size_t>(k)].translation().y() += 0.0005 * k;
  r.renderer.render({{r.plug, r.pose}});
  cv::Mat frame, rgb, mask;
  r.renderer.read_intensity(frame);
  image.upload(frame, {});
  const cv::Mat camera = frame(cv::Rect(win.x0, win.y0, win.width, win.height));
  render::SsdResult out;
  for (auto _ : state) {
    r.renderer.render_batch(r.plug, poses, win);
    if (gpu) {
      kernel.run(r.renderer, image, r.plug, out);
    } else {
      for (int k = 0; k < n; ++k) {
        r.renderer.read_color(rgb, k);
        r.renderer.read_mask(mask, k);
        render::ssd_reference(rgb, mask, camera, r.plug, out.ssd[static_cast<std::size_t>(k)],
                              out.pixels[static_cast<std::size_t>(k)]);
      }
    }
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(n * state.iterations());
}
void BM_Ssd16GpuRoi160x120(benchmark::State& s) {
  ssd(s, true, 16, 160, 120);
}
void BM_Ssd16ReadbackCpuRoi160x120(benchmark::State& s) {
  ssd(s, false, 16, 160, 120);
}
void BM_Ssd1GpuRoi160x120(benchmark::State& s) {
  ssd(s, true, 1, 160, 120);
}
void BM_Ssd16Gpu640x480(benchmark::State& s) {
  ssd(s, true, 16, 640, 480);
}
void BM_Ssd1Gpu640x480(benchmark::State& s) {
  ssd(s, true, 1, 640, 480);
}
VVS_RENDER_BENCHMARK(BM_Ssd16GpuRoi160x120, 5);
VVS_RENDER_BENCHMARK(BM_Ssd16ReadbackCpuRoi160x120, 5);
VVS_RENDER_BENCHMARK(BM_Ssd1GpuRoi160x120, 5);
VVS_RENDER_BENCHMARK(BM_Ssd16Gpu640x480, 3);
VVS_RENDER_BENCHMARK(BM_Ssd1Gpu640x480, 5);

// Upload of a 640x480 camera frame and its gradients in the whole image or
// in the part's window.
void gradients(benchmark::State& state, int w, int h) {
  Rig& r = rig();
  static render::GpuImage image(r.ctx, 640, 480);
  r.renderer.render({{r.plug, r.pose}});
  cv::Mat frame;
  r.renderer.read_intensity(frame);
  const render::Window win{320 - w / 2, 240 - h / 2, w, h};
  for (auto _ : state) {
    image.upload(frame, win);
    r.ctx.finish();
  }
  state.SetItemsProcessed(state.iterations());
}
void BM_Gradients640x480(benchmark::State& s) {
  gradients(s, 640, 480);
}
void BM_GradientsRoi160x120(benchmark::State& s) {
  gradients(s, 160, 120);
}
VVS_RENDER_BENCHMARK(BM_Gradients640x480, 5);
VVS_RENDER_BENCHMARK(BM_GradientsRoi160x120, 5);

// One Gauss-Newton system (JᵀJ, Jᵀr) from a rendered template against the
// camera frame: on the GPU (no readback), or read back and reduced on the CPU
// (the reference implementation, one thread). The template is rendered once;
// iterations reuse it, as the estimator does.
void normal_equations(benchmark::State& state, int w, int h, bool gpu) {
  Rig& r = rig();
  static render::GpuImage image(r.ctx, 640, 480);
  static render::NormalEquationsKernel kernel(r.ctx, 640, 480);
  r.renderer.render({{r.plug, r.pose}});
  cv::Mat frame, rgb, depth, mask, gxy;
  r.renderer.read_intensity(frame);
  image.upload(frame);
  render::gradient_reference(frame, image.gradient_region(), gxy);
  const render::Window win{320 - w / 2, 240 - h / 2, w, h};
  Eigen::Isometry3d start = r.pose;
  start.translation().x() += 0.001;
  r.renderer.render({{r.plug, start}}, win);
  render::NormalEquationsOptions o{r.plug, Eigen::Isometry3d::Identity(), 20.0};
  render::NormalEquations out;
  for (auto _ : state) {
    if (gpu) {
      kernel.run(r.renderer, 0, image, o, out);
    } else {
      r.renderer.read_color(rgb);
      r.renderer.read_depth(depth);
      r.renderer.read_mask(mask);
      render::normal_equations_reference(r.cal.left, win, rgb, depth, mask, frame, gxy,
                                         image.gradient_region(), o, out);
    }
    benchmark::DoNotOptimize(out);
  }
  state.counters["pixels"] = out.pixels;
  state.SetItemsProcessed(state.iterations());
}
void BM_NormalEquationsGpu640x480(benchmark::State& s) {
  normal_equations(s, 640, 480, true);
}
void BM_NormalEquationsGpuRoi160x120(benchmark::State& s) {
  normal_equations(s, 160, 120, true);
}
void BM_NormalEquationsReadbackCpuRoi160x120(benchmark::State& s) {
  normal_equations(s, 160, 120, false);
}
VVS_RENDER_BENCHMARK(BM_NormalEquationsGpu640x480, 5);
VVS_RENDER_BENCHMARK(BM_NormalEquationsGpuRoi160x120, 5);
VVS_RENDER_BENCHMARK(BM_NormalEquationsReadbackCpuRoi160x120, 5);

// Render + readback of intensity, depth and mask, 640x480: synchronous reads
// against PBO reads finished one frame later (the copy overlaps the next render).
void readback(benchmark::State& state, bool async) {
  Rig& r = rig();
  static render::AsyncReadback pbo(r.ctx, 640, 480, 6);
  cv::Mat rgb, depth, mask;
  int tickets[3] = {-1, -1, -1};
  for (auto _ : state) {
    r.renderer.render({{r.plug, r.pose}});
    if (async) {
      if (tickets[0] >= 0) {
        pbo.finish(tickets[0], rgb);
        pbo.finish(tickets[1], depth);
        pbo.finish(tickets[2], mask);
      }
      tickets[0] = pbo.start(r.renderer, render::Target::color);
      tickets[1] = pbo.start(r.renderer, render::Target::depth);
      tickets[2] = pbo.start(r.renderer, render::Target::mask);
    } else {
      r.renderer.read_color(rgb);
      r.renderer.read_depth(depth);
      r.renderer.read_mask(mask);
    }
  }
  if (tickets[0] >= 0)
    for (int t : tickets) pbo.finish(t, rgb);
  state.SetItemsProcessed(state.iterations());
}
void BM_Render640x480SyncReadback(benchmark::State& s) {
  readback(s, false);
}
void BM_Render640x480PboReadback(benchmark::State& s) {
  readback(s, true);
}
VVS_RENDER_BENCHMARK(BM_Render640x480SyncReadback, 5);
VVS_RENDER_BENCHMARK(BM_Render640x480PboReadback, 5);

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
VVS_RENDER_BENCHMARK(BM_Render640x480, 5);
VVS_RENDER_BENCHMARK(BM_Render640x480Readback, 5);
VVS_RENDER_BENCHMARK(BM_RenderRoi160x120Readback, 5);
VVS_RENDER_BENCHMARK(BM_RenderRoi80x60Readback, 5);

}  // namespace

int main(int argc, char** argv) {
  benchmark::AddCustomContext("gl_renderer", rig().ctx.info().gl_renderer);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
