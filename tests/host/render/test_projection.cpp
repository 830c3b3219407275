// The OpenGL projection from intrinsics: a vertex lands where cv::projectPoints
// puts it, for the whole image and for sub-windows (ROI), with depth in range.
#include <random>

#include <Eigen/Dense>  // before OpenCV's Eigen bridge
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "host/camera/stereo_calibration.hpp"
#include "host/render/projection.hpp"

namespace vvs::render {
namespace {

TEST(Projection, MatchesOpenCvForTheFullImageAndForSubWindows) {
  const auto rig =
      camera::load_stereo_calibration(VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml");
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> xy(-0.15, 0.15), z(0.3, 0.9);
  for (const auto* cam : {&rig.left, &rig.right}) {
    cv::Mat K;
    cv::eigen2cv(cam->K(), K);
    for (const Window win : {Window{0, 0, cam->width, cam->height}, Window{100, 50, 200, 120},
                             Window{-20, 300, 64, 64}}) {
      const Eigen::Matrix4f p = projection(cam->fx, cam->fy, cam->cx, cam->cy, win, 0.05, 5.0);
      for (int i = 0; i < 50; ++i) {
        const Eigen::Vector3d x(xy(rng), xy(rng), z(rng));
        std::vector<cv::Point2d> uv;
        cv::projectPoints(std::vector<cv::Point3d>{{x.x(), x.y(), x.z()}}, cv::Vec3d(0, 0, 0),
                          cv::Vec3d(0, 0, 0), K, cv::Mat(), uv);
        const Eigen::Vector2d got = window_pixel(p, win, x);
        // float matrix: well within the 0.25 px the renderer must meet
        EXPECT_NEAR(got.x(), uv[0].x, 1e-3);
        EXPECT_NEAR(got.y(), uv[0].y, 1e-3);
        const Eigen::Vector4f c = p * x.cast<float>().homogeneous();
        EXPECT_GT(c.z() / c.w(), -1.0f);
        EXPECT_LT(c.z() / c.w(), 1.0f);
      }
    }
  }
}

}  // namespace
}  // namespace vvs::render
