// vvs-kin: forward and inverse kinematics of the arm for operators and scripts.
//   vvs-kin --robot hw/models/robots/iiwa14.yaml fk 0 30 0 -60 0 45 0
//   vvs-kin --robot hw/models/robots/iiwa14.yaml ik 500 0 600 180 0 0 --psi 30
// Joints in degrees, positions in mm, orientations as roll/pitch/yaw in degrees
// (URDF convention: Rz(yaw)·Ry(pitch)·Rx(roll)); --csv for machine-readable output.
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/units.hpp"
#include "controller/kinematics/forward_kinematics.hpp"
#include "controller/kinematics/robot_model.hpp"
#include "controller/kinematics/srs_ik.hpp"

namespace {

using namespace vvs::kin;

std::string branch_name(Branch b) {
  std::string s;
  s += b.shoulder > 0 ? '+' : '-';
  s += b.elbow > 0 ? '+' : '-';
  s += b.wrist > 0 ? '+' : '-';
  return s;
}

std::string intervals_text(const PsiIntervals& iv, const char* sep) {
  if (iv.status != IkStatus::ok) return std::string(to_string(iv.status));
  if (iv.count == 0) return "none";
  std::string s;
  char buf[64];
  for (int i = 0; i < iv.count; ++i) {
    const auto& it = iv.items[static_cast<std::size_t>(i)];
    std::snprintf(buf, sizeof buf, "%s[%.3f, %.3f]", i ? sep : "", it.lo / vvs::kRadPerDeg,
                  it.hi / vvs::kRadPerDeg);
    s += buf;
  }
  return s;
}

void print_pose(const char* label, const Eigen::Isometry3d& t) {
  const Eigen::Vector3d p = t.translation() * 1e3,
                        rpy = rpy_from_rotation(t.linear()) / vvs::kRadPerDeg;
  std::printf("%-14s xyz_mm [%.4f, %.4f, %.4f]  rpy_deg [%.4f, %.4f, %.4f]\n", label, p.x(), p.y(),
              p.z(), rpy.x(), rpy.y(), rpy.z());
}

int run_fk(const RobotModel& m, const std::vector<double>& deg, bool csv) {
  Joints q;
  for (int i = 0; i < kJoints; ++i) q[i] = deg[static_cast<std::size_t>(i)] * vvs::kRadPerDeg;
  const auto flange = fk_flange(m, q), tool = fk_tool(m, q);
  const double psi = arm_angle(m, q);
  const Branch b = branch_of(m, q);
  const double w = manipulability(jacobian_tool(m, q));
  const bool inside = m.within_limits(q);
  if (csv) {
    const Eigen::Vector3d p = tool.translation() * 1e3,
                          r = rpy_from_rotation(tool.linear()) / vvs::kRadPerDeg;
    std::printf(
        "x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,psi_deg,branch,manipulability,within_limits\n");
    std::printf("%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%s,%.6g,%d\n", p.x(), p.y(), p.z(), r.x(),
                r.y(), r.z(), psi / vvs::kRadPerDeg, branch_name(b).c_str(), w, inside ? 1 : 0);
    return 0;
  }
  std::printf("robot %s\n", m.name.c_str());
  print_pose("flange", flange);
  print_pose("tool", tool);
  std::printf("arm angle      %.4f deg, branch %s (signs of DH theta2 theta4 theta6)\n",
              psi / vvs::kRadPerDeg, branch_name(b).c_str());
  std::printf("manipulability %.6g\n", w);
  if (!inside) std::printf("warning: the joints are outside the limits\n");
  return 0;
}

int run_ik(const RobotModel& m, const std::vector<double>& pose, double psi_deg, bool csv) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(pose[0], pose[1], pose[2]) * 1e-3;
  t.linear() = rotation_from_rpy(pose[3] * vvs::kRadPerDeg, pose[4] * vvs::kRadPerDeg,
                                 pose[5] * vvs::kRadPerDeg);
  const auto all = solve_ik_all(m, t, psi_deg * vvs::kRadPerDeg);
  if (csv) {
    std::printf(
        "branch,status,psi_deg,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,q7_deg,feasible_psi_"
        "deg\n");
  } else {
    std::printf("robot %s, arm angle %.3f deg\n", m.name.c_str(), psi_deg);
    print_pose("target tool", t);
  }
  int solved = 0;
  for (const auto& s : all) {
    const auto iv = feasible_psi(m, t, s.branch);
    const bool has = has_solution(s.status);
    solved += has ? 1 : 0;
    if (csv) {
      std::printf("%s,%s,%.6f", branch_name(s.branch).c_str(),
                  std::string(to_string(s.status)).c_str(), s.psi / vvs::kRadPerDeg);
      for (int i = 0; i < kJoints; ++i) {
        if (has)
          std::printf(",%.6f", s.q[i] / vvs::kRadPerDeg);
        else
          std::printf(",");
      }
      std::printf(",%s\n", intervals_text(iv, ";").c_str());
      continue;
    }
    std::printf("branch %s  %-17s", branch_name(s.branch).c_str(),
                std::string(to_string(s.status)).c_str());
    if (has) {
      std::printf(" q_deg [");
      for (int i = 0; i < kJoints; ++i)
        std::printf("%s%.3f", i ? ", " : "", s.q[i] / vvs::kRadPerDeg);
      std::printf("]");
    }
    std::printf("\n    feasible psi_deg: %s\n", intervals_text(iv, " ").c_str());
  }
  return solved > 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vvs-kin: forward and analytic inverse kinematics of the 7-DOF SRS arm."};
  std::string robot_file;
  bool csv = false;
  app.add_option("--robot", robot_file, "robot description (.yaml or .urdf)")->required();
  app.add_flag("--csv", csv, "comma-separated output with a header line");
  auto* fk = app.add_subcommand("fk", "tool and flange pose, arm angle and branch of joint angles");
  std::vector<double> joints_deg;
  fk->add_option("joints", joints_deg, "q1 .. q7 in degrees")->required()->expected(7);
  auto* ik = app.add_subcommand(
      "ik", "all 8 branches at an arm angle, and each branch's feasible arm angles");
  std::vector<double> pose;
  double psi_deg = 0.0;
  ik->add_option("pose", pose, "tool pose: x y z (mm) roll pitch yaw (deg)")
      ->required()
      ->expected(6);
  ik->add_option("--psi", psi_deg, "arm angle in degrees (default 0)");
  app.require_subcommand(1);
  CLI11_PARSE(app, argc, argv);

  try {
    const RobotModel m = load_robot(robot_file);
    if (fk->parsed()) return run_fk(m, joints_deg, csv);
    return run_ik(m, pose, psi_deg, csv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vvs-kin: %s\n", e.what());
    return 2;
  }
}
