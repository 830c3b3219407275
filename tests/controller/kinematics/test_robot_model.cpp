#include <fstream>
#include <regex>

#include <gtest/gtest.h>

#include "common/config_reader.hpp"
#include "controller/kinematics/forward_kinematics.hpp"
#include "controller/kinematics/urdf_robot.hpp"
#include "support/kin_fixtures.hpp"
#include "support/temp_dir.hpp"

namespace {

using namespace vvs::kin;
const std::string kUrdf = VVS_SOURCE_DIR "/hw/models/robots/iiwa14.urdf";
const std::string kYaml = VVS_SOURCE_DIR "/hw/models/robots/iiwa14.yaml";

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), {}};
}

template <typename F>
std::string error_of(F f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(RobotModel, Iiwa14YamlHasThePublishedDimensionsAndLimits) {
  const auto& m = vvs::test::iiwa14();
  EXPECT_EQ(m.name, "kuka-lbr-iiwa-14-r820");
  EXPECT_NEAR(m.d_m[0], 0.36, 1e-12);
  EXPECT_NEAR(m.d_m[2], 0.42, 1e-12);
  EXPECT_NEAR(m.d_m[4], 0.40, 1e-12);
  EXPECT_NEAR(m.d_m[6], 0.126, 1e-12);
  EXPECT_NEAR(m.limits[6].max_rad, 175 * M_PI / 180, 1e-12);
  EXPECT_NEAR(m.limits[4].max_velocity_rad_s, 130 * M_PI / 180, 1e-12);
  // Upright at zero: the flange 1.306 m above the base.
  const auto t = fk_flange(m, Joints::Zero());
  EXPECT_TRUE(t.translation().isApprox(Eigen::Vector3d(0, 0, 1.306), 1e-12));
  EXPECT_TRUE(t.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12));
}

TEST(RobotModel, UrdfAndYamlAgreeEverywhere) {
  const auto yaml = load_robot(kYaml);
  const auto urdf = load_robot(kUrdf);
  const auto chain = UrdfChain::load(kUrdf);
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 2000; ++trial) {
    const Joints q = vvs::test::random_joints(yaml, rng);
    const auto a = fk_flange(yaml, q), b = fk_flange(urdf, q), c = chain.fk(q);
    ASSERT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-12) << q.transpose();
    ASSERT_LT((a.matrix() - c.matrix()).cwiseAbs().maxCoeff(), 1e-12) << q.transpose();
  }
  for (std::size_t i = 0; i < kJoints; ++i) {
    EXPECT_NEAR(urdf.limits[i].min_rad, yaml.limits[i].min_rad, 1e-12);
    EXPECT_NEAR(urdf.limits[i].max_rad, yaml.limits[i].max_rad, 1e-12);
    EXPECT_NEAR(urdf.limits[i].max_velocity_rad_s, yaml.limits[i].max_velocity_rad_s, 1e-12);
  }
  EXPECT_EQ(urdf.direction, (std::array<int, 7>{1, 1, 1, 1, 1, 1, 1}));
}

TEST(RobotModel, UrdfJointTurningTheOtherWayGetsADirection) {
  // The same arm with joint 4 about +y: FK agrees once q4 is negated.
  vvs::test::TempDir dir;
  auto text = slurp(kUrdf);
  text = std::regex_replace(text, std::regex(R"(<axis xyz="0 -1 0"/>)"), R"(<axis xyz="0 1 0"/>)");
  const auto file = dir.write("flipped.urdf", text);
  const auto flipped = load_robot(file);
  EXPECT_EQ(flipped.direction[3], -1);
  const auto chain = UrdfChain::load(file);
  Joints q;
  q << 0.1, 0.5, -0.3, 1.1, 0.2, -0.7, 0.4;
  EXPECT_LT((fk_flange(flipped, q).matrix() - chain.fk(q).matrix()).cwiseAbs().maxCoeff(), 1e-12);
  Joints mirrored = q;
  mirrored[3] = -q[3];
  EXPECT_TRUE(fk_flange(flipped, q).isApprox(fk_flange(vvs::test::iiwa14(), mirrored), 1e-12));
}

TEST(RobotModel, NonSrsUrdfIsRefusedWithTheReason) {
  vvs::test::TempDir dir;
  const auto base = slurp(kUrdf);
  // An elbow offset: joint 4 is 50 mm off the line through shoulder and wrist.
  auto offset = std::regex_replace(base, std::regex(R"(<origin xyz="0 0 0.2155" rpy="0 0 0"/>)"),
                                   R"(<origin xyz="0.05 0 0.2155" rpy="0 0 0"/>)");
  EXPECT_NE(error_of([&] {
              load_robot(dir.write("offset.urdf", offset));
            }).find("is not an SRS arm the analytic IK can solve: joint 4 axis does not meet"),
            std::string::npos);
  auto prismatic = std::regex_replace(base, std::regex(R"(name="joint_a3" type="revolute")"),
                                      R"(name="joint_a3" type="prismatic")");
  EXPECT_NE(error_of([&] {
              load_robot(dir.write("prismatic.urdf", prismatic));
            }).find("joint 'joint_a3' is not revolute"),
            std::string::npos);
  auto tilted =
      std::regex_replace(base, std::regex(R"(<axis xyz="0 1 0"/>)"), R"(<axis xyz="1 0 0"/>)");
  EXPECT_NE(error_of([&] {
              load_robot(dir.write("tilted.urdf", tilted));
            }).find("joint 2 axis must be along base y"),
            std::string::npos);
  // Six moving joints.
  auto six = std::regex_replace(base, std::regex(R"(name="joint_a7" type="revolute")"),
                                R"(name="joint_a7" type="fixed")");
  EXPECT_NE(error_of([&] { load_robot(dir.write("six.urdf", six)); }).find("found 6 moving joints"),
            std::string::npos);
  EXPECT_NE(
      error_of([&] { load_robot(dir.write("broken.urdf", "<robot>")); }).find("not a valid URDF"),
      std::string::npos);
  EXPECT_NE(error_of([&] { load_robot(dir.path() / "absent.urdf"); }).find("no such URDF file"),
            std::string::npos);
  EXPECT_NE(
      error_of([&] { load_robot(dir.path() / "robot.json"); }).find("unknown robot description"),
      std::string::npos);
}

TEST(RobotModel, BranchingUrdfNeedsATip) {
  vvs::test::TempDir dir;
  auto text = slurp(kUrdf);
  text.replace(text.find("</robot>"), 8,
               R"(<link name="camera"/><joint name="cam" type="fixed"><parent link="link_0"/>)"
               R"(<child link="camera"/></joint></robot>)");
  const auto file = dir.write("branching.urdf", text);
  EXPECT_NE(error_of([&] { load_robot_urdf(file); }).find("branches; name the flange link"),
            std::string::npos);
  EXPECT_NO_THROW(load_robot_urdf(file, "flange"));
  EXPECT_NE(error_of([&] { load_robot_urdf(file, "nope"); }).find("no link named 'nope'"),
            std::string::npos);
}

TEST(RobotModel, YamlErrorsNameKeyOrStructure) {
  vvs::test::TempDir dir;
  const auto base = slurp(kYaml);
  auto bad_alpha = base;
  bad_alpha.replace(bad_alpha.find("alpha_deg: 90, "), 15, "alpha_deg: 45, ");
  EXPECT_NE(error_of([&] {
              load_robot(dir.write("a.yaml", bad_alpha));
            }).find("joint 2: alpha must be 90 deg, is 45"),
            std::string::npos);
  auto offset = base;
  offset.replace(offset.find("a_mm: 0, alpha_deg: 90,  min_deg: -170"), 8, "a_mm: 50,");
  EXPECT_NE(error_of([&] { load_robot(dir.write("b.yaml", offset)); }).find("joint 3: a must be 0"),
            std::string::npos);
  auto range = base;
  range.replace(range.find("max_velocity_deg_s: 85}"), 23, "max_velocity_deg_s: 0}");
  EXPECT_NE(error_of([&] {
              load_robot(dir.write("c.yaml", range));
            }).find("joints[0].max_velocity_deg_s: expected a number in [0.1, 10000], got 0"),
            std::string::npos);
  auto six = base.substr(0, base.rfind("  - {d_mm: 126"));
  EXPECT_NE(error_of([&] {
              load_robot(dir.write("d.yaml", six));
            }).find("joints: expected a list of 7 mappings, got 6 items"),
            std::string::npos);
  auto inverted = base;
  inverted.replace(inverted.find("min_deg: -175, max_deg: 175"), 27, "min_deg: 175, max_deg: -175");
  EXPECT_NE(error_of([&] {
              load_robot(dir.write("e.yaml", inverted));
            }).find("joints[6].min_deg: must be below max_deg"),
            std::string::npos);
}

}  // namespace
