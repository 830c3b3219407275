#pragma once
// Analytic inverse kinematics of a 7-DOF SRS arm in the arm-angle
// parametrisation of Shimizu et al. (IEEE T-RO 2008): for a tool pose, the
// elbow turns on a circle about the shoulder-wrist line; the arm angle ψ says
// where, measured from the reference plane (the elbow's place with θ3 = 0).
// With ψ fixed, each joint is a closed-form function of ψ:
//   θ1, θ3, θ5, θ7 = atan2(a_n sinψ + b_n cosψ + c_n, a_d sinψ + b_d cosψ + c_d)
//   θ2, θ6         = ±acos(a sinψ + b cosψ + c),        θ4 fixed by the pose.
// Eight branches (signs of θ2, θ4, θ6). The ψ where a joint meets a limit solve
// A sinψ + B cosψ + C = 0 in closed form, which gives the feasible ψ intervals.
//
// Everything here is real-time safe: no allocation, no exceptions, noexcept,
// fixed-size types (a test counts allocations). Outputs are always finite.

#include <array>
#include <cstdint>
#include <string_view>

#include <Eigen/Geometry>

#include "controller/kinematics/robot_model.hpp"

namespace vvs::kin {

enum class IkStatus : std::uint8_t {
  ok = 0,
  singular_shoulder,  // θ2 ≈ 0 (θ1, θ3 share an axis) or the wrist above the shoulder
                      // (reference plane undefined): the indeterminate joint kept its hint
  singular_elbow,     // θ4 ≈ 0: arm stretched, at the edge of the workspace
  singular_wrist,     // θ6 ≈ 0 (θ5, θ7 share an axis): θ5 kept its hint
  unreachable,        // the wrist is out of the arm's reach
  joint_limit,        // no ψ (in tracking: no ψ of this branch) keeps every joint in limits
  step_limit,         // tracking: the solution would move a joint faster than its limit
  invalid_input,      // NaN/inf, a rotation that is not orthonormal, or a bad hint
};
std::string_view to_string(IkStatus s) noexcept;
// ok and the singular_* statuses carry a solution inside the joint limits.
constexpr bool has_solution(IkStatus s) noexcept {
  return s <= IkStatus::singular_wrist;
}

// Signs of θ2 (shoulder), θ4 (elbow) and θ6 (wrist), in DH terms.
struct Branch {
  int shoulder = 1;
  int elbow = 1;
  int wrist = 1;
  friend bool operator==(const Branch&, const Branch&) = default;
};
inline constexpr int kBranches = 8;
constexpr int branch_index(Branch b) noexcept {
  return (b.shoulder < 0 ? 1 : 0) | (b.elbow < 0 ? 2 : 0) | (b.wrist < 0 ? 4 : 0);
}
constexpr Branch branch_at(int index) noexcept {
  return {index & 1 ? -1 : 1, index & 2 ? -1 : 1, index & 4 ? -1 : 1};
}
Branch branch_of(const RobotModel& m, const Joints& q) noexcept;

struct IkSolution {
  IkStatus status = IkStatus::invalid_input;
  // has_solution(status): the joints, within limits. joint_limit from solve_ik:
  // where the joints would be (for diagnosis, not to command). Otherwise the hint
  // (tracking: the previous joints) or zeros: finite, never a jump.
  Joints q = Joints::Zero();
  double psi = 0.0;
  Branch branch;
};

struct PsiInterval {
  double lo = 0.0;
  double hi = 0.0;
};
// Feasible arm angles in [-π, π]; a set wrapping through ±π is two intervals.
struct PsiIntervals {
  IkStatus status = IkStatus::invalid_input;  // ok, unreachable or invalid_input
  std::array<PsiInterval, 24> items{};
  int count = 0;
};

// One branch at arm angle ψ. `hint` (optional) gives the indeterminate joints
// at singularities (θ1 at the shoulder, θ5 at the wrist); without it they are 0.
IkSolution solve_ik(const RobotModel& m, const Eigen::Isometry3d& base_T_tool, double psi,
                    Branch branch, const Joints* hint = nullptr) noexcept;
// All eight branches at ψ, indexed by branch_index.
std::array<IkSolution, kBranches> solve_ik_all(const RobotModel& m,
                                               const Eigen::Isometry3d& base_T_tool, double psi,
                                               const Joints* hint = nullptr) noexcept;
// The arm angles at which `branch` keeps every joint inside its limits.
PsiIntervals feasible_psi(const RobotModel& m, const Eigen::Isometry3d& base_T_tool, Branch branch,
                          const Joints* hint = nullptr) noexcept;
// No previous configuration (start-up, teaching, a new target): a solution
// within the limits at `preferred_psi` if any branch has one there; otherwise,
// in the first branch that has feasible arm angles, the one nearest to it.
// Status joint_limit if no branch has any feasible ψ.
IkSolution solve_ik_any(const RobotModel& m, const Eigen::Isometry3d& base_T_tool,
                        double preferred_psi = 0.0) noexcept;
// The arm angle of a configuration (solve_ik with it and branch_of(q) gives q back).
double arm_angle(const RobotModel& m, const Joints& q) noexcept;

struct TrackOptions {
  double dt_s = 0.001;   // control period: each joint may move max_velocity · dt
  bool use_psi = false;  // false: keep the elbow where it was; true: aim at `psi`
  double psi = 0.0;
};
// Tracking mode for the 1 ms loop: keeps the previous branch (switching the
// shoulder or wrist sign only where θ2 or θ6 passes through zero, where the
// motion is continuous), picks the ψ that keeps the elbow nearest its previous
// place (or the requested ψ), moved to the nearest feasible ψ if a joint would
// leave its limits. If that needs a joint faster than max_velocity, ψ moves
// just as far as the joints allow (so a requested ψ is approached, not jumped
// to). Never returns a jump: if no ψ keeps every joint step within
// max_velocity · dt, status is step_limit and q stays q_prev.
IkSolution track_ik(const RobotModel& m, const Eigen::Isometry3d& base_T_tool, const Joints& q_prev,
                    const TrackOptions& options = {}) noexcept;

}  // namespace vvs::kin
