#pragma once
// The on-line trajectory generator: turns displacement + image-cycle packets
// arriving at the vision rate into a hand pose every control period Δt.
//   paper   equations (15)-(16) of Nammoto et al. exactly: a cosine blend from
//           the current velocity v0 to v1 over T/2, then constant v1, so that
//           p(T + Δt) - p0 = Δp; a new packet starts a new segment from the
//           current pose and velocity (position and velocity continuous).
//   project jerk-bounded tracking of the velocity Δp / T̂, where T̂ is an online
//           estimate of the real packet period (early or late packets change
//           nothing abruptly), within Cartesian velocity, acceleration and jerk
//           limits, and a smooth stop when packets stop coming.
// Rotation uses the same profiles on the rotation vector; each tick's increment
// is composed on SO(3) (R ← exp(Δθ)·R), never added as Euler angles.
// Real-time safe: no allocation, no exceptions, noexcept.

#include <Eigen/Geometry>

namespace vvs::otg {

enum class OtgMode { paper, project };

struct OtgLimits {
  double max_velocity_m_s = 0.25;
  double max_acceleration_m_s2 = 5.0;
  double max_jerk_m_s3 = 1000.0;
  double max_angular_velocity_rad_s = 1.0;
  double max_angular_acceleration_rad_s2 = 20.0;
  double max_angular_jerk_rad_s3 = 4000.0;
};

struct OtgConfig {
  OtgMode mode = OtgMode::paper;
  double period_s = 0.001;        // Δt, the control cycle
  OtgLimits limits;               // project mode, and the stop in both modes
  double period_smoothing = 0.2;  // project: weight of a new inter-arrival in T̂
  double timeout_cycles = 2.5;    // project: no packet for this many T̂ -> stop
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

class Otg {
 public:
  explicit Otg(const OtgConfig& config) noexcept : config_(config) {}

  // At `pose` (enable, re-enable): no segment; at rest unless velocities are given
  // (tools and tests that start from a moving state).
  void reset(const Eigen::Isometry3d& pose,
             const Eigen::Vector3d& velocity_m_s = Eigen::Vector3d::Zero(),
             const Eigen::Vector3d& angular_velocity_rad_s = Eigen::Vector3d::Zero()) noexcept;
  // A packet that arrived at time `now_s` (the caller's clock, s). Its segment
  // starts from the current state. The caller validates packets first.
  void command(const OtgPacket& packet, double now_s) noexcept;
  // Smooth stop within the limits (watchdog, hold, supervisor), in both modes.
  void stop() noexcept;
  bool stopping() const noexcept { return stopping_; }
  // At rest: stopped, or never commanded.
  bool at_rest() const noexcept;
  // Advance one control period.
  const HandState& step() noexcept;

  const HandState& state() const noexcept { return state_; }
  double time_s() const noexcept { return time_s_; }
  double estimated_period_s() const noexcept { return period_estimate_s_; }
  const OtgConfig& config() const noexcept { return config_; }

 private:
  void step_paper() noexcept;
  void step_tracking(const Eigen::Vector3d& v_goal, const Eigen::Vector3d& w_goal) noexcept;

  OtgConfig config_;
  HandState state_;
  double time_s_ = 0.0;  // the generator's own clock, advanced by Δt per step
  bool active_ = false;  // a segment is running
  bool stopping_ = false;
  // Paper segment: start, T, velocities at the start and the target.
  double segment_t_s_ = 0.0;
  double segment_cycle_s_ = 0.01;
  Eigen::Vector3d p0_ = Eigen::Vector3d::Zero(), v0_ = Eigen::Vector3d::Zero(),
                  v1_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d w0_ = Eigen::Vector3d::Zero(), w1_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d theta_ = Eigen::Vector3d::Zero();  // rotation-vector progress in the segment
  // Project mode: the velocities to track and the period estimate.
  Eigen::Vector3d v_goal_ = Eigen::Vector3d::Zero(), w_goal_ = Eigen::Vector3d::Zero();
  double period_estimate_s_ = 0.0;
  double last_packet_s_ = -1.0;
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

}  // namespace vvs::otg
