#pragma once
// The PBVS law (1)-(2) of docs/paper.md: the hand displacement
// that servoes ObjectM to the taught pose relative to ObjectF, from both
// objects' poses in the left camera frame Σ_L.
//   [Δp; Δo] = −λ · diag(R_Lᵀ, R_Lᵀ) · [[I₃, S(T)], [0, I₃]] · e
// with T = T_M^H expressed in Σ_L (the hand-to-object vector; the caller
// rotates it from Σ_H with the hand's current orientation), and the error e:
//   so3 (default): the goal is the transform X* = X_F · X_r (the taught
//        relative pose composed as a transform); e = [p_M − p*; θu(R_M R*ᵀ)],
//        θu the rotation vector, valid for any angle;
//   paper: the paper's arithmetic, s* = [p_F + p_r; o_F + o_r] with o the
//        roll, pitch, yaw angles (R = Rz Ry Rx) added and subtracted as vectors;
//        only valid for small angles.
// The output is in the robot base frame Σ: Δp in metres, Δo a rotation vector.
// Pure and allocation-free; real-time safe.

#include <Eigen/Geometry>

namespace vvs::pbvs {

enum class OrientationError { so3, paper };

struct PbvsParameters {
  double gain = 0.5;  // λ, per command
  // Fine approach (0: off): within fine_m and fine_rad of the goal λ falls
  // linearly with the larger of the two error ratios, to fine_gain at zero.
  // At rest the hand follows an average of about 2/λ frames' estimates, so a
  // low gain there averages their noise away (the stationary spread goes as
  // √(λ / (2 − λ)) of one frame's) while the approach keeps `gain`'s speed.
  double fine_gain = 0;
  double fine_m = 0.001;
  double fine_rad = 0.5 * 3.14159265358979323846 / 180;
  Eigen::Matrix3d base_to_left = Eigen::Matrix3d::Identity();  // R_L: Σ -> Σ_L
  OrientationError orientation = OrientationError::so3;
};

struct PbvsInput {
  Eigen::Isometry3d left_T_m = Eigen::Isometry3d::Identity();  // ObjectM in Σ_L
  Eigen::Isometry3d left_T_f = Eigen::Isometry3d::Identity();  // ObjectF in Σ_L
  Eigen::Isometry3d f_T_goal = Eigen::Isometry3d::Identity();  // taught: M relative to F
  Eigen::Vector3d hand_to_m_left = Eigen::Vector3d::Zero();    // T_M^H in Σ_L (m)
};

struct PbvsOutput {
  Eigen::Vector3d dp = Eigen::Vector3d::Zero();  // Σ, metres
  Eigen::Vector3d dw = Eigen::Vector3d::Zero();  // Σ, rotation vector (rad)
  Eigen::Matrix<double, 6, 1> error = Eigen::Matrix<double, 6, 1>::Zero();  // e in Σ_L
};

// θu, the rotation vector of R (valid for any angle below π).
Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& r);

// Roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) and back, for the paper mode.
Eigen::Vector3d rpy(const Eigen::Matrix3d& r);
Eigen::Matrix3d from_rpy(const Eigen::Vector3d& rpy);

// λ for an error e (`gain` unless the fine approach is on and e is inside it).
double effective_gain(const PbvsParameters& parameters, const Eigen::Matrix<double, 6, 1>& e);

PbvsOutput pbvs_step(const PbvsParameters& parameters, const PbvsInput& input);

// The hand displacement (Σ) that moves the goal's pose by `goal_motion` (a
// transform left-multiplied in Σ_L, e.g. ObjectF's predicted motion over the
// next image cycle): the feed-forward added to pbvs_step's output while ObjectF
// moves. The same coupling as the law, at gain 1; `error` stays zero.
PbvsOutput goal_feed_forward(const PbvsParameters& parameters, const PbvsInput& input,
                             const Eigen::Isometry3d& goal_motion);

}  // namespace vvs::pbvs
