// The GPU image gradients and Gauss-Newton normal equations against their CPU
// definitions, and PBO readback against the synchronous one, on llvmpipe.
#include <cmath>
#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "host/render/async_readback.hpp"
#include "host/render/normal_equations_kernel.hpp"

namespace vvs::render {
namespace {

struct Kernels : ::testing::Test {
  GlContext ctx{GlContextOptions{}};
  camera::StereoCalibration rig =
      camera::load_stereo_calibration(VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml");
  PartRenderer r{ctx, rig.left};
  int plug = r.add_part(parts::load_part(VVS_SOURCE_DIR "/hw/models/parts/plug.yaml").mesh);
  int jack = r.add_part(parts::load_part(VVS_SOURCE_DIR "/hw/models/parts/jack.yaml").mesh);
  Eigen::Isometry3d truth = [] {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    // Turned half about x: the plug's frame runs from its tip back along the pin
    // (hw/models/parts/make_parts.py); this shows the camera its grip and pin from the side.
    t.linear() = (Eigen::AngleAxisd(0.6, Eigen::Vector3d(-1, 0.4, 0.2).normalized()) *
                  Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    t.translation() = Eigen::Vector3d(0.005, -0.01, 0.45);
    return t;
  }();

  // The camera frame: the plug at `truth`, blurred a little (a real lens),
  // plus seeded Gaussian noise of `sigma` grey levels.
  cv::Mat camera_frame(double sigma, double blur = 1.0) {
    r.render({{plug, truth}});
    cv::Mat grey, noisy;
    r.read_intensity(grey);
    if (blur > 0) cv::GaussianBlur(grey, grey, cv::Size(5, 5), blur);
    grey.convertTo(noisy, CV_32F);
    cv::Mat noise(grey.size(), CV_32F);
    cv::theRNG().state = 7;
    cv::randn(noise, 0, sigma);
    noisy += noise;
    noisy.convertTo(grey, CV_8U);
    return grey;
  }
};

// exp of a pose increment (v, ω) as the kernel's Jacobian models it:
// P ↦ R(ω) P + v.
Eigen::Isometry3d increment(const Eigen::Matrix<double, 6, 1>& xi) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = xi.tail<3>();
  if (w.norm() > 0) t.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  t.translation() = xi.head<3>();
  return t;
}

TEST_F(Kernels, GradientsEqualOpenCvsSobelInTheImageAndInARegion) {
  const cv::Mat frame = camera_frame(3);
  GpuImage image(ctx, frame.cols, frame.rows);
  for (const Window& region : {Window{0, 0, 640, 480}, Window{250, 180, 170, 90},
                               Window{600, 440, 100, 100} /* clipped at the corner */}) {
    image.upload(frame, region);
    cv::Mat gpu, cpu;
    image.read_gradients(gpu);
    gradient_reference(frame, region, cpu);
    ASSERT_EQ(gpu.size(), cpu.size());
    EXPECT_LE(cv::norm(gpu, cpu, cv::NORM_INF), 1e-4) << region.x0 << "," << region.y0;
    if (region.x0 < 600) {
      EXPECT_GT(cv::norm(cpu, cv::NORM_INF), 10.0);  // the part is there
    }
  }
  EXPECT_EQ(image.gradient_region().width, 40);  // clipped to the image
  EXPECT_THROW(image.upload(cv::Mat(480, 640, CV_8UC3)), std::invalid_argument);
}

TEST_F(Kernels, NormalEquationsEqualTheCpuReference) {
  const cv::Mat frame = camera_frame(2);
  const Window win{200, 120, 260, 240};
  GpuImage image(ctx, frame.cols, frame.rows);
  image.upload(frame, Window{win.x0 - 8, win.y0 - 8, win.width + 16, win.height + 16});
  cv::Mat gxy;
  gradient_reference(frame, image.gradient_region(), gxy);
  NormalEquationsKernel kernel(ctx, 640, 480);
  // The template 2 mm and 1° away from the truth, the jack partly over it.
  Eigen::Isometry3d start = truth;
  start.translation() += Eigen::Vector3d(0.002, -0.001, 0.0);
  start.rotate(Eigen::AngleAxisd(0.017, Eigen::Vector3d::UnitY()));
  Eigen::Isometry3d jack_pose = truth;
  jack_pose.translation() += Eigen::Vector3d(0.03, 0.02, -0.05);
  r.render({{plug, start}, {jack, jack_pose}}, win);
  cv::Mat rgb, depth, mask;
  r.read_color(rgb);
  r.read_depth(depth);
  r.read_mask(mask);
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.0004, -0.0002, 0.001, 0.002, -0.003, 0.001;
  for (const NormalEquationsOptions& o :
       {NormalEquationsOptions{plug, Eigen::Isometry3d::Identity(), 0.0},
        NormalEquationsOptions{plug, increment(xi), 0.0},
        NormalEquationsOptions{plug, increment(xi), 10.0},
        NormalEquationsOptions{-1, Eigen::Isometry3d::Identity(), 5.0}}) {
    NormalEquations gpu, cpu;
    kernel.run(r, 0, image, o, gpu);
    normal_equations_reference(rig.left, win, rgb, depth, mask, frame, gxy, image.gradient_region(),
                               o, cpu);
    SCOPED_TRACE(testing::Message() << "part " << o.part_id << " huber " << o.huber_k);
    EXPECT_GT(cpu.pixels, 1000u);
    // Pixels on the edge of the gradient region may fall either side in float.
    EXPECT_NEAR(gpu.pixels, cpu.pixels, 1 + cpu.pixels / 2000);
    for (int m = 0; m < 6; ++m) {
      for (int n = 0; n < 6; ++n) {
        const double scale = std::sqrt(cpu.jtj(m, m) * cpu.jtj(n, n));
        EXPECT_NEAR(gpu.jtj(m, n), cpu.jtj(m, n), 2e-4 * scale) << m << "," << n;
      }
      const double scale = std::sqrt(cpu.jtj(m, m) * cpu.cost);
      EXPECT_NEAR(gpu.jtr(m), cpu.jtr(m), 2e-4 * scale) << m;
    }
    EXPECT_NEAR(gpu.cost, cpu.cost, 1e-3 * cpu.cost);
    EXPECT_NEAR(gpu.weighted_cost, cpu.weighted_cost, 1e-3 * cpu.weighted_cost);
    if (o.huber_k > 0) {
      EXPECT_LT(cpu.weighted_cost, cpu.cost);  // outliers down-weighted
    } else {
      EXPECT_DOUBLE_EQ(cpu.weighted_cost, cpu.cost);
    }
  }
  // Only the jack's pixels: fewer than with every part.
  NormalEquations only_jack, all;
  kernel.run(r, 0, image, {jack, Eigen::Isometry3d::Identity(), 0.0}, only_jack);
  kernel.run(r, 0, image, {-1, Eigen::Isometry3d::Identity(), 0.0}, all);
  EXPECT_GT(only_jack.pixels, 200u);
  EXPECT_LT(only_jack.pixels, all.pixels);
}

TEST_F(Kernels, TheAnalyticJacobianMatchesFiniteDifferencesOfTheCost) {
  // d cost / d ξ_k = 2 (Jᵀr)_k: central differences of the kernel's own cost
  // over small updates agree with its analytic gradient, for all six axes.
  const cv::Mat frame = camera_frame(1);
  GpuImage image(ctx, frame.cols, frame.rows);
  image.upload(frame);
  NormalEquationsKernel kernel(ctx, 640, 480);
  Eigen::Isometry3d start = truth;
  start.pretranslate(Eigen::Vector3d(0.001, -0.0007, 0.002));
  r.render({{plug, start}}, Window{170, 90, 300, 300});
  NormalEquations at;
  kernel.run(r, 0, image, {plug, Eigen::Isometry3d::Identity(), 0.0}, at);
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> e = Eigen::Matrix<double, 6, 1>::Zero();
    e[k] = k < 3 ? 1e-4 : 2e-4;  // 0.1 mm, 0.01°
    NormalEquations plus, minus;
    kernel.run(r, 0, image, {plug, increment(e), 0.0}, plus);
    kernel.run(r, 0, image, {plug, increment(-e), 0.0}, minus);
    ASSERT_EQ(plus.pixels, at.pixels);
    const double numeric = (plus.cost - minus.cost) / (2 * e[k]);
    EXPECT_NEAR(numeric, 2 * at.jtr[k], 0.03 * 2 * at.jtr.cwiseAbs().maxCoeff()) << "axis " << k;
  }
}

TEST_F(Kernels, GaussNewtonOnOneTemplateRecoversALateralOffset) {
  // Iterating the kernel with the accumulated update (no re-rendering) pulls
  // a template 2.5 mm off sideways back onto the truth: reusing one template
  // over iterations works. Lateral (x, y) only, as the paper's hybrid method
  // does per camera: one camera and the template's own pixels see depth and
  // tilt poorly (the stereo estimator's business).
  const cv::Mat frame = camera_frame(2, 0.0);
  const Window win{170, 90, 300, 300};
  GpuImage image(ctx, frame.cols, frame.rows);
  image.upload(frame);
  NormalEquationsKernel kernel(ctx, 640, 480);
  Eigen::Isometry3d start = truth;
  start.pretranslate(Eigen::Vector3d(0.002, -0.0015, 0.0));
  r.render({{plug, start}}, win);
  NormalEquationsOptions o{plug, Eigen::Isometry3d::Identity(), 20.0};
  NormalEquations first, last;
  for (int it = 0; it < 10; ++it) {
    NormalEquations& ne = it == 0 ? first : last;
    kernel.run(r, 0, image, o, ne);
    ASSERT_GT(ne.pixels, 1000u);
    Eigen::Matrix<double, 6, 1> step = Eigen::Matrix<double, 6, 1>::Zero();
    step.head<2>() = -ne.jtj.topLeftCorner<2, 2>().ldlt().solve(ne.jtr.head<2>());
    o.delta = increment(step) * o.delta;
  }
  const Eigen::Vector3d error = (o.delta * start).translation() - truth.translation();
  EXPECT_LT(error.head<2>().norm(), 0.0001) << error.transpose();  // from 2.5 mm to < 0.1 mm
  // Down to the noise (σ² = 4) plus texture resampling (about 19 grey² per pixel
  // in this view, from about 660 at the start).
  EXPECT_LT(last.cost / last.pixels, 0.05 * first.cost / first.pixels);
}

TEST_F(Kernels, KernelsRefuseWindowsTheirInputsDoNotCover) {
  const cv::Mat frame = camera_frame(0);
  GpuImage image(ctx, frame.cols, frame.rows);
  image.upload(frame, Window{0, 0, 100, 100});
  NormalEquationsKernel kernel(ctx, 640, 480);
  r.render({{plug, truth}}, Window{200, 120, 260, 240});
  NormalEquations ne;
  EXPECT_THROW(kernel.run(r, 0, image, {}, ne), std::invalid_argument);  // no gradients there
  image.upload(frame);
  EXPECT_THROW(kernel.run(r, 1, image, {}, ne), std::invalid_argument);  // layer not rendered
  NormalEquationsKernel small(ctx, 100, 100);
  EXPECT_THROW(small.run(r, 0, image, {}, ne), std::invalid_argument);  // window too large
}

TEST_F(Kernels, AsyncReadbackEqualsTheSynchronousReadForEveryTarget) {
  AsyncReadback readback(ctx, 640, 480, 4);
  std::vector<Eigen::Isometry3d> poses(3, truth);
  poses[1].translation().x() += 0.01;
  poses[2].translation().y() += 0.01;
  const Window win{150, 100, 320, 260};
  r.render_batch(plug, poses, win);
  // Four copies in flight at once (colour, depth, mask of different layers).
  const int t_color = readback.start(r, Target::color, 1);
  const int t_depth = readback.start(r, Target::depth, 2);
  const int t_mask = readback.start(r, Target::mask, 0);
  const int t_color0 = readback.start(r, Target::color, 0);
  EXPECT_EQ(readback.in_flight(), 4);
  EXPECT_THROW(readback.start(r, Target::mask, 0), std::logic_error);  // every slot busy
  cv::Mat a_color, a_depth, a_mask, a_color0, s_color, s_depth, s_mask, s_color0;
  ctx.finish();
  EXPECT_TRUE(readback.ready(t_depth));
  readback.finish(t_depth, a_depth);
  readback.finish(t_color, a_color);
  readback.finish(t_mask, a_mask);
  readback.finish(t_color0, a_color0);
  EXPECT_EQ(readback.in_flight(), 0);
  EXPECT_THROW(readback.finish(t_mask, a_mask), std::invalid_argument);  // already finished
  r.read_color(s_color, 1);
  r.read_depth(s_depth, 2);
  r.read_mask(s_mask, 0);
  r.read_color(s_color0, 0);
  ASSERT_EQ(a_color.size(), cv::Size(win.width, win.height));
  EXPECT_EQ(cv::norm(a_color, s_color, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a_depth, s_depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a_mask, s_mask, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a_color0, s_color0, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a_color, a_color0, cv::NORM_L1), 0.0);  // distinct layers really
  EXPECT_GT(cv::countNonZero(a_mask), 1000);
  // A render after start() does not change what the started read returns.
  const int t = readback.start(r, Target::mask, 0);
  r.render({{plug, poses[1]}}, win);
  cv::Mat later;
  readback.finish(t, later);
  EXPECT_EQ(cv::norm(later, s_mask, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace vvs::render
