// PartRenderer on llvmpipe: silhouettes land within 0.25 px of what
// cv::projectPoints predicts (both paper cameras, full image and sub-windows),
// metric depth within 0.1 mm, masks with occlusion, textured parts.
#include <cmath>
#include <numbers>
#include <random>
#include <thread>

#include <Eigen/Dense>  // before OpenCV's Eigen bridge
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "host/render/part_renderer.hpp"

namespace vvs::render {
namespace {

parts::Mesh cube(float edge_m) {
  parts::Mesh m;
  const float h = edge_m / 2;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = static_cast<float>(sign);
      const Eigen::Vector3f a = Eigen::Vector3f::Unit((axis + 1) % 3) * h;
      const Eigen::Vector3f b = Eigen::Vector3f::Unit((axis + 2) % 3) * h;
      const auto base = static_cast<std::uint32_t>(m.positions.size());
      for (const Eigen::Vector3f& c :
           {Eigen::Vector3f(n * h - a - b), Eigen::Vector3f(n * h + a - b),
            Eigen::Vector3f(n * h + a + b), Eigen::Vector3f(n * h - a + b)}) {
        m.positions.push_back(c);
        m.normals.push_back(n);
        m.bounds.extend(c);
      }
      for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + i);
    }
  }
  return m;
}

struct Fixture : ::testing::Test {
  GlContext ctx{GlContextOptions{}};
  camera::StereoCalibration rig =
      camera::load_stereo_calibration(VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml");
};

Eigen::Isometry3d random_pose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(3.0 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized())
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.05 * u(rng), 0.05 * u(rng), 0.5 + 0.1 * u(rng));
  return t;
}

TEST_F(Fixture, CubeSilhouettesLandWithinAQuarterPixelOfOpenCv) {
  std::mt19937_64 rng(11);
  const float edge = 0.06f;
  const parts::Mesh m = cube(edge);
  for (const auto* cam : {&rig.left, &rig.right}) {
    PartRenderer r(ctx, *cam);
    const int id = r.add_part(m);
    cv::Mat K;
    cv::eigen2cv(cam->K(), K);
    for (int trial = 0; trial < 4; ++trial) {
      // The right camera looks at the rig's common point from its side.
      Eigen::Isometry3d pose = random_pose(rng);
      if (cam == &rig.right) pose = rig.right_T_left * pose;
      std::vector<cv::Point3d> corners;
      for (int k = 0; k < 8; ++k) {
        const Eigen::Vector3d c((k & 1 ? 1 : -1) * edge / 2., (k & 2 ? 1 : -1) * edge / 2.,
                                (k & 4 ? 1 : -1) * edge / 2.);
        const Eigen::Vector3d p = pose * c;
        corners.emplace_back(p.x(), p.y(), p.z());
      }
      std::vector<cv::Point2d> uv;
      cv::projectPoints(corners, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, cv::Mat(), uv);
      std::vector<cv::Point2f> uvf(uv.begin(), uv.end()), hull;
      cv::convexHull(uvf, hull);
      cv::Rect box = cv::boundingRect(hull);
      for (const Window win :
           {r.full_window(), Window{box.x - 7, box.y - 5, box.width + 15, box.height + 12}}) {
        r.render({{id, pose}}, win);
        cv::Mat mask;
        r.read_mask(mask);
        int inside = 0, wrong = 0;
        double worst = 0;
        for (int y = 0; y < mask.rows; ++y) {
          for (int x = 0; x < mask.cols; ++x) {
            const cv::Point2f centre(static_cast<float>(x + win.x0),
                                     static_cast<float>(y + win.y0));
            const double d = cv::pointPolygonTest(hull, centre, true);  // > 0 inside
            const bool gpu = mask.at<std::uint8_t>(y, x) == id + 1;
            inside += gpu;
            if (gpu != (d > 0)) {
              ++wrong;
              worst = std::max(worst, std::abs(d));
            }
          }
        }
        EXPECT_GT(inside, 500);
        EXPECT_LT(worst, 0.25) << wrong << " pixels disagree, the worst " << worst
                               << " px from the projected outline";
      }
    }
  }
}

TEST_F(Fixture, DepthIsMetricToATenthOfAMillimetre) {
  // A 200 mm square plate, tilted 30 deg, 500 mm in front of the left camera.
  parts::Mesh plate;
  for (const Eigen::Vector3f& c :
       {Eigen::Vector3f(-0.1f, -0.1f, 0), Eigen::Vector3f(0.1f, -0.1f, 0),
        Eigen::Vector3f(0.1f, 0.1f, 0), Eigen::Vector3f(-0.1f, 0.1f, 0)}) {
    plate.positions.push_back(c);
    plate.normals.emplace_back(0, 0, -1);
  }
  plate.indices = {0, 1, 2, 0, 2, 3};
  PartRenderer r(ctx, rig.left);
  const int id = r.add_part(plate);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.5236, Eigen::Vector3d::UnitY()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0.01, -0.02, 0.5);
  r.render({{id, pose}});
  cv::Mat depth, mask;
  r.read_depth(depth);
  r.read_mask(mask);
  const Eigen::Vector3d n = pose.linear() * Eigen::Vector3d::UnitZ();
  const double nd = n.dot(pose.translation());
  double worst = 0;
  int checked = 0;
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      if (mask.at<std::uint8_t>(y, x) != id + 1) {
        ASSERT_EQ(depth.at<float>(y, x), 0.0f);
        continue;
      }
      const Eigen::Vector3d ray((x - rig.left.cx) / rig.left.fx, (y - rig.left.cy) / rig.left.fy,
                                1);
      const double z = nd / n.dot(ray);  // the plane's depth along this pixel's ray
      worst = std::max(worst, std::abs(depth.at<float>(y, x) - z));
      ++checked;
    }
  }
  EXPECT_GT(checked, 10000);
  EXPECT_LT(worst, 1e-4);
}

TEST_F(Fixture, MasksNameEachPartAndTheNearerOneWins) {
  PartRenderer r(ctx, rig.left);
  const int a = r.add_part(cube(0.04f));
  const int b = r.add_part(cube(0.04f));
  Eigen::Isometry3d pa = Eigen::Isometry3d::Identity(), pb = Eigen::Isometry3d::Identity();
  pa.translation() = Eigen::Vector3d(-0.01, 0, 0.45);  // nearer, overlapping b
  pb.translation() = Eigen::Vector3d(0.02, 0, 0.55);
  r.render({{b, pb}, {a, pa}});
  cv::Mat mask;
  r.read_mask(mask);
  const Eigen::Vector2d ca = rig.left.project(pa.translation());
  const Eigen::Vector2d cb = rig.left.project(pb.translation() + Eigen::Vector3d(0.015, 0, 0));
  EXPECT_EQ(mask.at<std::uint8_t>(static_cast<int>(ca.y()), static_cast<int>(ca.x())), a + 1);
  EXPECT_EQ(mask.at<std::uint8_t>(static_cast<int>(cb.y()), static_cast<int>(cb.x())), b + 1);
  EXPECT_EQ(mask.at<std::uint8_t>(5, 5), 0);
  // Rendered in the other order, the result is the same (depth test, not order).
  cv::Mat again;
  r.render({{a, pa}, {b, pb}});
  r.read_mask(again);
  EXPECT_EQ(cv::countNonZero(mask != again), 0);
}

// One face of a cube turned 45° about y faces the camera at 45°: its grey is
// the shading formula's, headlight or a light from the side.
TEST_F(Fixture, ShadingFollowsTheLightModel) {
  parts::Mesh m = cube(0.06f);
  m.base_color = {0.8f, 0.8f, 0.8f};
  PartRenderer r(ctx, rig.left);
  const int id = r.add_part(m);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() =
      Eigen::AngleAxisd(0.25 * std::numbers::pi, Eigen::Vector3d::UnitY()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0, 0, 0.5);
  // The -z and +x faces, both turned 45° from the camera, each sampled at
  // its centre's projection.
  const Eigen::Vector3d nz = pose.linear() * Eigen::Vector3d(0, 0, -1);
  const Eigen::Vector3d nx = pose.linear() * Eigen::Vector3d(1, 0, 0);
  const auto grey_at = [&](const Eigen::Vector3d& n) {
    cv::Mat grey;
    r.render({{id, pose}});
    r.read_intensity(grey);
    const Eigen::Vector2d u = rig.left.project(pose.translation() + 0.03 * n);
    return static_cast<double>(grey.at<std::uint8_t>(static_cast<int>(std::lround(u.y())),
                                                     static_cast<int>(std::lround(u.x()))));
  };
  const auto expect = [](double shade) { return 255 * std::min(1.0, 0.8 * shade); };
  // Headlight (the default): 0.35 + 0.65 |n·v|, about 45° for both faces.
  const Eigen::Vector3d v_z = -(pose.translation() + 0.03 * nz).normalized();
  EXPECT_NEAR(grey_at(nz), expect(0.35 + 0.65 * std::abs(nz.dot(v_z))), 1.5);
  // A light towards the camera's -x lights the -z face (turned towards it)
  // and leaves the +x face at its ambient level; a highlight adds white.
  Shading side;
  side.light_direction = Eigen::Vector3d(-1, 0, 0);
  side.ambient = 0.2;
  side.diffuse = 0.8;
  r.set_shading(side);
  EXPECT_NEAR(grey_at(nx), expect(0.2 + 0.8 * std::max(0.0, nx.dot(Eigen::Vector3d(-1, 0, 0)))),
              1.5);
  EXPECT_NEAR(grey_at(nz), expect(0.2 + 0.8 * std::max(0.0, nz.dot(Eigen::Vector3d(-1, 0, 0)))),
              1.5);
  const double matte = grey_at(nz);
  side.specular = 0.5;
  r.set_shading(side);
  EXPECT_GT(grey_at(nz), matte + 20);  // the -z face's normal halves light and view
  side.ambient = -0.1;
  EXPECT_THROW(r.set_shading(side), std::invalid_argument);
}

TEST_F(Fixture, FacesNameEachTriangle) {
  const parts::Mesh m = cube(0.06f);
  PartRenderer r(ctx, rig.left);
  const int id = r.add_part(m);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0, 0, 0.5);
  r.render({{id, pose}});
  cv::Mat faces, mask;
  r.read_faces(faces);
  r.read_mask(mask);
  ASSERT_EQ(faces.type(), CV_16UC1);
  // The cube's -z face (axis 2, sign -1: triangles 8 and 9) faces the camera;
  // its two triangles split it along the diagonal from corner 0 to corner 2.
  const auto at = [&](double x, double y) {
    const Eigen::Vector2d u = rig.left.project(pose.translation() + Eigen::Vector3d(x, y, -0.03));
    return faces.at<std::uint16_t>(static_cast<int>(std::lround(u.y())),
                                   static_cast<int>(std::lround(u.x())));
  };
  const std::uint16_t t1 = at(0.015, -0.015), t2 = at(-0.015, 0.015);
  EXPECT_NE(t1, t2);
  EXPECT_TRUE((t1 == 9 && t2 == 10) || (t1 == 10 && t2 == 9)) << t1 << " " << t2;
  EXPECT_EQ(cv::countNonZero((faces > 0) != (mask > 0)), 0);  // a face wherever the part is
}

TEST_F(Fixture, TexturedPartsShowTheirTexture) {
  const auto plug = parts::load_part(VVS_SOURCE_DIR "/hw/models/parts/plug.yaml");
  PartRenderer r(ctx, rig.left);
  const int id = r.add_part(plug.mesh);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0, 0, 0.35);
  r.render({{id, pose}});
  cv::Mat grey, mask;
  r.read_intensity(grey);
  r.read_mask(mask);
  const cv::Mat on = mask == id + 1;
  ASSERT_GT(cv::countNonZero(on), 2000);
  cv::Scalar mean, stddev;
  cv::meanStdDev(grey, mean, stddev, on);
  EXPECT_GT(stddev[0], 8.0);                   // the blob texture, not a flat colour
  EXPECT_EQ(cv::countNonZero(grey & ~on), 0);  // background stays black
}

TEST_F(Fixture, ABatchOfSixteenEqualsSixteenSingleRendersPixelForPixel) {
  const auto plug = parts::load_part(VVS_SOURCE_DIR "/hw/models/parts/plug.yaml");
  PartRenderer r(ctx, rig.left);
  const int id = r.add_part(plug.mesh);
  std::mt19937_64 rng(5);
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < 16; ++k) poses.push_back(random_pose(rng));
  const Window roi{200, 120, 240, 240};
  r.render_batch(id, poses, roi);
  std::vector<cv::Mat> grey(16), depth(16), mask(16);
  for (int k = 0; k < 16; ++k) {
    r.read_intensity(grey[static_cast<std::size_t>(k)], k);
    r.read_depth(depth[static_cast<std::size_t>(k)], k);
    r.read_mask(mask[static_cast<std::size_t>(k)], k);
  }
  int differing_layers = 0;
  for (int k = 0; k < 16; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    r.render({{id, poses[kk]}}, roi);
    cv::Mat g, d, m;
    r.read_intensity(g);
    r.read_depth(d);
    r.read_mask(m);
    EXPECT_EQ(cv::countNonZero(g != grey[kk]), 0) << "layer " << k;
    EXPECT_EQ(cv::countNonZero(d != depth[kk]), 0) << "layer " << k;
    EXPECT_EQ(cv::countNonZero(m != mask[kk]), 0) << "layer " << k;
    if (k > 0 && cv::countNonZero(m != mask[kk - 1]) > 0) ++differing_layers;
  }
  EXPECT_GT(differing_layers, 10);  // the poses differ, so the layers do
  EXPECT_THROW(r.read_mask(mask[0], 3), std::invalid_argument);  // a plain render fills layer 0
  EXPECT_THROW(r.render_batch(id, std::vector<Eigen::Isometry3d>(17), roi), std::invalid_argument);
}

TEST_F(Fixture, OnlyTheContextsThreadMayRender) {
  PartRenderer r(ctx, rig.left);
  const int id = r.add_part(cube(0.05f));
  bool threw = false;
  std::thread([&] {
    try {
      r.render({{id, Eigen::Isometry3d::Identity()}});
    } catch (const std::logic_error&) {
      threw = true;
    }
  }).join();
  EXPECT_TRUE(threw);
}

}  // namespace
}  // namespace vvs::render
