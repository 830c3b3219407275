// The GPU masked SSD against its CPU definition, on a batch of 16 renders.
#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "host/render/ssd_kernel.hpp"

namespace vvs::render {
namespace {

TEST(SsdKernel, EqualsTheCpuReferenceForEveryLayer) {
  GlContext ctx{GlContextOptions{}};
  const auto rig =
      camera::load_stereo_calibration(VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml");
  const auto plug = parts::load_part(VVS_SOURCE_DIR "/hw/models/parts/plug.yaml");
  const auto jack = parts::load_part(VVS_SOURCE_DIR "/hw/models/parts/jack.yaml");
  PartRenderer r(ctx, rig.left);
  const int p = r.add_part(plug.mesh);
  const int j = r.add_part(jack.mesh);
  SsdKernel ssd(ctx, rig.left.width, rig.left.height);
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.linear() =
      Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 0.3, 0).normalized()).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(0.01, 0.0, 0.4);
  const Window win{180, 100, 280, 280};
  // The "camera image" (the whole frame): the plug at the true pose, with noise.
  r.render({{p, truth}});
  cv::Mat camera;
  r.read_intensity(camera);
  cv::Mat noise(camera.size(), CV_16S);
  cv::randn(noise, 0, 5);
  camera.convertTo(camera, CV_16S);
  camera += noise;
  camera.convertTo(camera, CV_8U);
  GpuImage image(ctx, rig.left.width, rig.left.height);
  image.upload(camera, {});  // the SSD needs no gradients
  const cv::Mat in_window = camera(cv::Rect(win.x0, win.y0, win.width, win.height));
  // 16 hypotheses: the truth first, then central-difference style steps.
  std::vector<Eigen::Isometry3d> poses(16, truth);
  for (int k = 1; k < 16; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    poses[kk].translation()[k % 3] += (k % 2 ? 1 : -1) * 0.001 * (1 + k / 6);
    poses[kk].rotate(Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitZ()));
  }
  r.render_batch(p, poses, win);
  SsdResult gpu;
  ssd.run(r, image, p, gpu);
  ASSERT_EQ(gpu.layers, 16);
  cv::Mat rgb, mask;
  for (int k = 0; k < 16; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    r.read_color(rgb, k);
    r.read_mask(mask, k);
    double want = 0;
    std::uint32_t pixels = 0;
    ssd_reference(rgb, mask, in_window, p, want, pixels);
    EXPECT_EQ(gpu.pixels[kk], pixels) << "layer " << k;
    EXPECT_GT(pixels, 1000u);
    EXPECT_NEAR(gpu.ssd[kk], want, 1e-5 * want) << "layer " << k;
    if (k > 0) {
      EXPECT_LT(gpu.ssd[0] / gpu.pixels[0], gpu.ssd[kk] / gpu.pixels[kk]) << k;
    }
  }
  // Two parts in one scene: part_id picks one part's pixels.
  Eigen::Isometry3d jp = truth;
  jp.translation() += Eigen::Vector3d(0.03, 0.02, 0.05);
  r.render({{p, truth}, {j, jp}}, win);
  SsdResult only_jack, both;
  ssd.run(r, image, j, only_jack);
  ssd.run(r, image, -1, both);
  r.read_color(rgb);
  r.read_mask(mask);
  double want_j = 0, want_all = 0;
  std::uint32_t n_j = 0, n_all = 0;
  ssd_reference(rgb, mask, in_window, j, want_j, n_j);
  ssd_reference(rgb, mask, in_window, -1, want_all, n_all);
  EXPECT_EQ(only_jack.pixels[0], n_j);
  EXPECT_EQ(both.pixels[0], n_all);
  EXPECT_GT(n_all, n_j);
  EXPECT_NEAR(only_jack.ssd[0], want_j, 1e-5 * want_j);
  EXPECT_NEAR(both.ssd[0], want_all, 1e-5 * want_all);
  // A camera image the window does not lie in, and one of the wrong size.
  GpuImage small(ctx, 320, 240);
  EXPECT_THROW(ssd.run(r, small, p, gpu), std::invalid_argument);
  EXPECT_THROW(image.upload(cv::Mat(10, 10, CV_8U)), std::invalid_argument);
}

}  // namespace
}  // namespace vvs::render
