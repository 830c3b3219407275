#pragma once
// The on-line trajectory generator: turns displacement + image-cycle packets
// arriving at the vision rate into a hand pose every control period Δt.
//
// What a stream of SERVO packets means, in both modes: each packet adds its
// displacement (Δp, Δo) to a target pose; the generator moves the hand to that
// target, so the hand's displacement over a stream is the sum of the packets'
// (what a segment has not delivered when the next packet comes is carried into
// the next one, never dropped).
//   paper   equations (15)-(16) of Nammoto et al. for the displacement still to
//           go: a cosine blend from the current velocity v0 to v1 over T/2, then
//           constant v1, so that p(T + Δt) - p0 = Δ. Where that segment would
//           leave a limit (Cartesian speed and acceleration, the joints' speed and
//           acceleration through `JointRates`), the project generator below takes
//           it instead, within every limit. Where no limit is reached it is
//           eq. (15)-(16) exactly.
//   project jerk-limited tracking of the packet's velocity Δp / T̂ (T̂ an online
//           estimate of the real packet period) until the next packet is due
//           (in a stream: up to half a period late), plus feedback on what is
//           still to go, then capped where braking at the limits could no longer
//           stop on the target: steady packets give a steady speed, late ones no
//           stop-and-go, and the hand settles on the target when they stop.
// Stops (watchdog, hold, supervisor) brake along the present direction of motion
// within the acceleration and jerk limits: the acceleration across the motion is
// dropped at once (path-maintaining braking; the paper's profile steps the
// acceleration at each packet anyway), so the hand stays on the straight
// continuation of its motion.
// Rotation uses the same profiles on the rotation vector; each tick's increment
// is composed on SO(3) (R ← exp(Δθ)·R), never added as Euler angles.
// Real-time safe: no allocation, no exceptions, noexcept.

#include <Eigen/Geometry>

namespace vvs::otg {

enum class OtgMode { paper, project };

struct OtgLimits {
  double max_velocity_m_s = 0.25;
  double max_acceleration_m_s2 = 5.0;
  double max_jerk_m_s3 = 1000.0;  // the project generator, and every stop
  double max_angular_velocity_rad_s = 1.0;
  double max_angular_acceleration_rad_s2 = 20.0;
  double max_angular_jerk_rad_s3 = 4000.0;
};

struct OtgConfig {
  OtgMode mode = OtgMode::paper;
  double period_s = 0.001;        // Δt, the control cycle
  OtgLimits limits;               // both modes, and every stop
  double period_smoothing = 0.2;  // weight of a new inter-arrival in T̂ (project generator)
};

// The commanded hand state: base_T_hand and its velocities (base frame).
struct HandState {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d velocity_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_velocity_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration_m_s2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_acceleration_rad_s2 = Eigen::Vector3d::Zero();
};

struct OtgPacket {
  Eigen::Vector3d delta_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d delta_rotation_rad = Eigen::Vector3d::Zero();  // rotation vector, base frame
  double image_cycle_s = 0.01;                                   // T
};

// The joints' rates per unit hand twist where the arm stands (q̇ = rates · [v; ω],
// as the tracking IK moves them), with the speed and acceleration each joint may
// use. The generator keeps |rates·[v; ω]| and |rates·[a; α]| within them.
using Twist = Eigen::Matrix<double, 6, 1>;
using JointVector = Eigen::Matrix<double, 7, 1>;
struct JointRates {
  Eigen::Matrix<double, 7, 6> rates = Eigen::Matrix<double, 7, 6>::Zero();
  JointVector max_velocity = JointVector::Constant(1e300);
  JointVector max_acceleration = JointVector::Constant(1e300);
};

class Otg {
 public:
  explicit Otg(const OtgConfig& config) noexcept : config_(config) {}

  // At `pose` (enable, re-enable): the target is the pose; at rest unless
  // velocities are given (tools and tests that start from a moving state).
  void reset(const Eigen::Isometry3d& pose,
             const Eigen::Vector3d& velocity_m_s = Eigen::Vector3d::Zero(),
             const Eigen::Vector3d& angular_velocity_rad_s = Eigen::Vector3d::Zero()) noexcept;
  // A packet taken at `now_s`, the generator's own clock (time_s()): its displacement
  // joins the target; the segment starts from the current state. After a stop
  // the target starts again from the present pose. The caller validates packets.
  void command(const OtgPacket& packet, double now_s, const JointRates* joints = nullptr) noexcept;
  // Brake along the present direction of motion, within the limits.
  void stop() noexcept;
  bool stopping() const noexcept { return stopping_; }
  // At rest: stopped, settled on the target, or never commanded.
  bool at_rest() const noexcept;
  // Still on the way to the target: a paper segment, before T + Δt into it; a
  // limited one and project mode, until the hand has settled on it. False while
  // stopping.
  bool delivering() const noexcept;
  // Advance one control period.
  const HandState& step() noexcept;

  const HandState& state() const noexcept { return state_; }
  double time_s() const noexcept { return time_s_; }
  double estimated_period_s() const noexcept { return period_estimate_s_; }
  // Paper mode: the present segment is the limited generator's, not eq. (15)-(16).
  bool limited() const noexcept { return limited_; }
  // The share of the acceleration limits the joints leave this segment (≤ 1).
  double acceleration_scale() const noexcept { return acceleration_scale_; }
  // The hand's displacement still to go to the target: position, rotation vector.
  Eigen::Vector3d remaining_position_m() const noexcept;
  Eigen::Vector3d remaining_rotation_rad() const noexcept;
  const OtgConfig& config() const noexcept { return config_; }

 private:
  void step_paper() noexcept;
  void step_project() noexcept;
  // step_project's parts: the twist to head for, scaled to the speed limits,
  // and the snap onto the target once within it and all but still.
  void goal_twist(double a_max, double al_max, Eigen::Vector3d& v_goal,
                  Eigen::Vector3d& w_goal) const noexcept;
  void scale_to_limits(Eigen::Vector3d& v_goal, Eigen::Vector3d& w_goal) const noexcept;
  void snap_when_settled() noexcept;
  void step_stop() noexcept;

  OtgConfig config_;
  HandState state_;
  double time_s_ = 0.0;  // the generator's own clock, advanced by Δt per step
  bool active_ = false;  // a segment is running
  bool stopping_ = false;
  // The pose the packets add up to.
  Eigen::Vector3d target_position_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d target_rotation_ = Eigen::Matrix3d::Identity();
  // Paper segment: start, T, velocities at the start and the end.
  double segment_t_s_ = 0.0;
  double segment_cycle_s_ = 0.01;
  Eigen::Vector3d p0_ = Eigen::Vector3d::Zero(), v0_ = Eigen::Vector3d::Zero(),
                  v1_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d w0_ = Eigen::Vector3d::Zero(), w1_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d theta_ = Eigen::Vector3d::Zero();  // rotation-vector progress in the segment
  // Project mode: the period estimate, and this segment's limits (the joints'
  // share of the Cartesian ones).
  double period_estimate_s_ = 0.0;
  double last_packet_s_ = -1.0;
  long stream_packets_ = 0;
  Eigen::Vector3d v_ff_ = Eigen::Vector3d::Zero(), w_ff_ = Eigen::Vector3d::Zero();
  JointRates joints_;
  bool have_joints_ = false;
  bool limited_ = false;  // project mode, or a paper segment that would leave a limit
  double acceleration_scale_ = 1.0;
};

// Paper equation (15): the velocity the segment ends at.
Eigen::Vector3d paper_end_velocity(const Eigen::Vector3d& delta, const Eigen::Vector3d& v0,
                                   double cycle_s, double period_s) noexcept;
// Paper equation (16): displacement from the segment start at time t into it, and
// its velocity.
Eigen::Vector3d paper_displacement(const Eigen::Vector3d& v0, const Eigen::Vector3d& v1,
                                   double cycle_s, double t) noexcept;
Eigen::Vector3d paper_velocity(const Eigen::Vector3d& v0, const Eigen::Vector3d& v1, double cycle_s,
                               double t) noexcept;
// Whether the paper segment (Δ, v0, T) stays within the limits (and the joints',
// if given) all along.
bool paper_segment_fits(const Eigen::Vector3d& delta_p, const Eigen::Vector3d& delta_o,
                        const Eigen::Vector3d& v0, const Eigen::Vector3d& w0, double cycle_s,
                        const OtgConfig& config, const JointRates* joints) noexcept;
// How far a stop from speed v (acceleration a0 along the motion) travels at
// deceleration a_max and jerk j_max, with the period's discretisation: the bound
// every stop keeps. Units as given (m or rad).
double braking_distance(double v, double a0, double a_max, double j_max, double period_s) noexcept;

}  // namespace vvs::otg
