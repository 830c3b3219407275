#include "controller/kinematics/urdf_robot.hpp"

#include <cmath>
#include <sstream>

#include <urdf_parser/urdf_parser.h>

#include "controller/kinematics/forward_kinematics.hpp"

namespace vvs::kin {
namespace {

Eigen::Isometry3d to_eigen(const urdf::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return t;
}

// Distance between two lines (point, unit direction), and the point on line a
// nearest to line b.
double line_distance(const Eigen::Vector3d& pa, const Eigen::Vector3d& da,
                     const Eigen::Vector3d& pb, const Eigen::Vector3d& db,
                     Eigen::Vector3d* nearest_on_a) {
  const Eigen::Vector3d n = da.cross(db);
  const Eigen::Vector3d w = pb - pa;
  if (n.norm() < 1e-12) {  // parallel
    if (nearest_on_a) *nearest_on_a = pa;
    return (w - w.dot(da) * da).norm();
  }
  if (nearest_on_a) {
    const double t = w.cross(db).dot(n) / n.squaredNorm();
    *nearest_on_a = pa + t * da;
  }
  return std::abs(w.dot(n)) / n.norm();
}

}  // namespace

UrdfChain UrdfChain::load(const std::filesystem::path& file, const std::string& tip) {
  const std::string where = file.string() + ": ";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw RobotModelError(where + "no such URDF file");
  const auto model = urdf::parseURDFFile(file.string());
  if (!model) throw RobotModelError(where + "not a valid URDF (urdfdom could not parse it)");
  UrdfChain c;
  c.name_ = model->getName();

  // Walk from the root to the tip: through the only child, or towards `tip`.
  std::vector<urdf::JointConstSharedPtr> path;
  if (!tip.empty()) {
    auto link = model->getLink(tip);
    if (!link) throw RobotModelError(where + "no link named '" + tip + "'");
    for (; link->parent_joint; link = model->getLink(link->parent_joint->parent_link_name)) {
      path.insert(path.begin(), link->parent_joint);
    }
    c.tip_ = tip;
  } else {
    auto link = model->getRoot();
    while (!link->child_joints.empty()) {
      if (link->child_joints.size() > 1) {
        throw RobotModelError(where + "link '" + link->name +
                              "' branches; name the flange link (tip) to use");
      }
      path.push_back(link->child_joints.front());
      link = model->getLink(link->child_joints.front()->child_link_name);
    }
    c.tip_ = link->name;
  }

  Eigen::Isometry3d pending = Eigen::Isometry3d::Identity();
  int n = 0;
  for (const auto& j : path) {
    pending = pending * to_eigen(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::FIXED) continue;
    if (j->type != urdf::Joint::REVOLUTE && j->type != urdf::Joint::CONTINUOUS) {
      throw RobotModelError(where + "joint '" + j->name +
                            "' is not revolute: an SRS arm has 7 revolute joints");
    }
    if (n == kJoints)
      throw RobotModelError(where + "more than 7 moving joints up to '" + c.tip_ + "'");
    const auto idx = static_cast<std::size_t>(n++);
    c.before_[idx] = pending;
    pending = Eigen::Isometry3d::Identity();
    c.axis_[idx] = Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z).normalized();
    auto& l = c.limits_[idx];
    if (j->type == urdf::Joint::CONTINUOUS || !j->limits) {
      throw RobotModelError(where + "joint '" + j->name + "' has no position limits");
    }
    l.min_rad = j->limits->lower;
    l.max_rad = j->limits->upper;
    l.max_velocity_rad_s = j->limits->velocity;
  }
  if (n != kJoints) {
    throw RobotModelError(where + "found " + std::to_string(n) + " moving joints up to '" + c.tip_ +
                          "', an SRS arm has 7");
  }
  c.after_ = pending;
  return c;
}

Eigen::Isometry3d UrdfChain::fk(const Joints& q) const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < kJoints; ++i) {
    t = t * before_[i] * Eigen::AngleAxisd(q[static_cast<Eigen::Index>(i)], axis_[i]);
  }
  return t * after_;
}

void UrdfChain::zero_pose_axes(std::array<Eigen::Vector3d, kJoints>& axis,
                               std::array<Eigen::Vector3d, kJoints>& point) const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < kJoints; ++i) {
    t = t * before_[i];
    axis[i] = t.linear() * axis_[i];
    point[i] = t.translation();
  }
}

RobotModel load_robot_urdf(const std::filesystem::path& file, const std::string& tip) {
  const auto chain = UrdfChain::load(file, tip);
  const std::string where = file.string() + ": robot '" + chain.robot_name() + "' ";
  std::array<Eigen::Vector3d, kJoints> axis, point;
  chain.zero_pose_axes(axis, point);
  constexpr double kTol = 1e-6;
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ(), y = Eigen::Vector3d::UnitY();
  auto fail = [&](const std::string& why) {
    throw RobotModelError(where + "is not an SRS arm the analytic IK can solve: " + why);
  };
  // Upright at zero: odd joints along base z through the base origin's z axis,
  // even joints along base y; the DH frames then turn them (z, y, z, -y, z, y, z).
  const std::array<Eigen::Vector3d, kJoints> dh_axis = {z, y, z, -y, z, y, z};
  RobotModel m;
  m.name = chain.robot_name();
  for (std::size_t i = 0; i < kJoints; ++i) {
    const double dot = axis[i].dot(dh_axis[i]);
    if (std::abs(std::abs(dot) - 1) > kTol) {
      fail("joint " + std::to_string(i + 1) + " axis must be along base " +
           (i % 2 == 0 ? "z" : "y") + " at q = 0 (the arm upright)");
    }
    m.direction[i] = dot > 0 ? 1 : -1;
    m.limits[i] = chain.limits()[i];
  }
  // All axes must meet the vertical line x = y = 0: the shoulder (1-2-3), the
  // elbow (4) and the wrist (5-6-7) lie on it at q = 0.
  std::array<double, kJoints> height{};
  for (std::size_t i = 0; i < kJoints; ++i) {
    Eigen::Vector3d on_line;
    if (line_distance(Eigen::Vector3d::Zero(), z, point[i], axis[i], &on_line) > kTol) {
      fail("joint " + std::to_string(i + 1) + " axis does not meet the base z axis at q = 0");
    }
    height[i] = i % 2 == 0 ? std::nan("") : on_line.z();
  }
  const double shoulder = height[1], elbow = height[3], wrist = height[5];
  const Eigen::Vector3d flange = chain.fk(Joints::Zero()).translation();
  if (std::hypot(flange.x(), flange.y()) > kTol)
    fail("the flange is not on the base z axis at q = 0");
  if (!(elbow > shoulder + kTol) || !(wrist > elbow + kTol) || flange.z() < wrist - kTol) {
    fail("shoulder, elbow, wrist and flange must follow each other upwards at q = 0");
  }
  m.d_m = {shoulder, 0, elbow - shoulder, 0, wrist - elbow, 0, flange.z() - wrist};
  m.a_m = {};
  m.alpha_rad = {-M_PI / 2, M_PI / 2, M_PI / 2, -M_PI / 2, -M_PI / 2, M_PI / 2, 0};
  // What remains between DH frame 7 and the URDF's tip link is the flange.
  m.dh7_T_flange = fk_dh7(m, Joints::Zero()).inverse() * chain.fk(Joints::Zero());
  try {
    check_srs(m);
  } catch (const RobotModelError& e) {
    throw RobotModelError(file.string() + ": " + e.what());
  }
  return m;
}

}  // namespace vvs::kin
