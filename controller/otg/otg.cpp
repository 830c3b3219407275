#include "controller/otg/otg.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace vvs::otg {
namespace {

using Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d exp_so3(const Vector3d& rv) noexcept {
  const double angle = rv.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rv / angle).toRotationMatrix();
}

Vector3d clamp_norm(const Vector3d& v, double max) noexcept {
  const double n = v.norm();
  return n > max && n > 0 ? Vector3d(v * (max / n)) : v;
}

// One period of jerk-limited tracking of a goal velocity: the acceleration heads
// for the largest value from which the jerk limit can still bring it to zero
// exactly as the velocity arrives (a = sqrt(2·j·|e|)), never above a_max, and
// changes by at most j·Δt per period.
void track_velocity(Vector3d& v, Vector3d& a, const Vector3d& goal, double v_max, double a_max,
                    double j_max, double dt) noexcept {
  const Vector3d g = clamp_norm(goal, v_max);
  // The velocity change still to come from the present acceleration if it were
  // ramped to zero at the jerk limit.
  const Vector3d coming = a * (a.norm() / (2 * j_max));
  const Vector3d e = g - v - coming;
  const double en = e.norm();
  Vector3d a_goal = Vector3d::Zero();
  if (en > 0) a_goal = e / en * std::min({a_max, std::sqrt(2 * j_max * en), en / dt});
  const Vector3d a_next = a + clamp_norm(a_goal - a, j_max * dt);
  // The speed limit caps growth only: a stop that starts above it (paper mode has
  // no speed limit) brakes at the acceleration limit instead of stepping down.
  const Vector3d v_next = v + 0.5 * (a + a_next) * dt;
  v = clamp_norm(v_next, std::max(v_max, v.norm()));
  a = a_next;
}

}  // namespace

Vector3d paper_end_velocity(const Vector3d& delta, const Vector3d& v0, double cycle_s,
                            double period_s) noexcept {
  return (4 * delta - v0 * cycle_s) / (3 * cycle_s + 4 * period_s);
}

Vector3d paper_displacement(const Vector3d& v0, const Vector3d& v1, double T, double t) noexcept {
  if (t <= T / 2) {
    const double blend = t * t / T - T / (8 * kPi * kPi) * (1 - std::cos(4 * kPi * t / T));
    return blend * (v1 - v0) + v0 * t;
  }
  return v1 * t - (v1 - v0) * (T / 4);
}

Vector3d paper_velocity(const Vector3d& v0, const Vector3d& v1, double T, double t) noexcept {
  if (t <= T / 2) return (2 * t / T - std::sin(4 * kPi * t / T) / (2 * kPi)) * (v1 - v0) + v0;
  return v1;
}

void Otg::reset(const Eigen::Isometry3d& pose, const Vector3d& velocity_m_s,
                const Vector3d& angular_velocity_rad_s) noexcept {
  state_ = HandState{};
  state_.position_m = pose.translation();
  state_.rotation = pose.linear();
  state_.velocity_m_s = velocity_m_s;
  state_.angular_velocity_rad_s = angular_velocity_rad_s;
  // A moving start behaves like a segment already running at that velocity.
  active_ = !velocity_m_s.isZero() || !angular_velocity_rad_s.isZero();
  if (active_) {
    segment_cycle_s_ = config_.period_s;
    segment_t_s_ = segment_cycle_s_;  // past T/2: constant velocity from here
    p0_ = state_.position_m - velocity_m_s * segment_t_s_;
    v0_ = v1_ = velocity_m_s;
    w0_ = w1_ = angular_velocity_rad_s;
    theta_ = angular_velocity_rad_s * segment_t_s_;
  }
  stopping_ = false;
  v_goal_ = velocity_m_s;
  w_goal_ = angular_velocity_rad_s;
  period_estimate_s_ = 0.0;
  last_packet_s_ = -1.0;
}

bool Otg::at_rest() const noexcept {
  return !active_ ||
         (stopping_ && state_.velocity_m_s.isZero(1e-12) &&
          state_.angular_velocity_rad_s.isZero(1e-12) && state_.acceleration_m_s2.isZero(1e-12) &&
          state_.angular_acceleration_rad_s2.isZero(1e-12));
}

void Otg::command(const OtgPacket& pk, double now_s) noexcept {
  const double dt = config_.period_s;
  stopping_ = false;
  active_ = true;
  if (config_.mode == OtgMode::paper) {
    segment_t_s_ = 0.0;
    segment_cycle_s_ = pk.image_cycle_s;
    p0_ = state_.position_m;
    v0_ = state_.velocity_m_s;
    w0_ = state_.angular_velocity_rad_s;
    v1_ = paper_end_velocity(pk.delta_position_m, v0_, pk.image_cycle_s, dt);
    w1_ = paper_end_velocity(pk.delta_rotation_rad, w0_, pk.image_cycle_s, dt);
    theta_.setZero();
    return;
  }
  // Project mode: the period estimate follows the real arrivals, bounded to
  // ±50 % of the sender's own T so one outlier cannot swing it.
  const double T = pk.image_cycle_s;
  if (last_packet_s_ < 0 || period_estimate_s_ <= 0) {
    period_estimate_s_ = T;
  } else {
    const double measured = std::clamp(now_s - last_packet_s_, 0.5 * T, 1.5 * T);
    period_estimate_s_ += config_.period_smoothing * (measured - period_estimate_s_);
  }
  last_packet_s_ = now_s;
  // Δp over the next (estimated) cycle, one period of which this tick already uses.
  const double span = std::max(period_estimate_s_, dt);
  v_goal_ = pk.delta_position_m / span;
  w_goal_ = pk.delta_rotation_rad / span;
}

void Otg::stop() noexcept {
  if (!active_) return;
  stopping_ = true;
}

const HandState& Otg::step() noexcept {
  time_s_ += config_.period_s;
  if (!active_) return state_;
  if (stopping_) {
    step_tracking(Vector3d::Zero(), Vector3d::Zero());
  } else if (config_.mode == OtgMode::paper) {
    step_paper();
  } else {
    const bool overdue = last_packet_s_ >= 0 &&
                         time_s_ - last_packet_s_ > config_.timeout_cycles * period_estimate_s_;
    if (overdue) stopping_ = true;
    step_tracking(overdue ? Vector3d::Zero() : v_goal_, overdue ? Vector3d::Zero() : w_goal_);
  }
  return state_;
}

void Otg::step_paper() noexcept {
  const double dt = config_.period_s, T = segment_cycle_s_;
  segment_t_s_ += dt;
  const double t = segment_t_s_;
  const Vector3d v_before = state_.velocity_m_s, w_before = state_.angular_velocity_rad_s;
  state_.position_m = p0_ + paper_displacement(v0_, v1_, T, t);
  state_.velocity_m_s = paper_velocity(v0_, v1_, T, t);
  const Vector3d theta_next = paper_displacement(w0_, w1_, T, t);
  state_.rotation = exp_so3(theta_next - theta_) * state_.rotation;
  theta_ = theta_next;
  state_.angular_velocity_rad_s = paper_velocity(w0_, w1_, T, t);
  state_.acceleration_m_s2 = (state_.velocity_m_s - v_before) / dt;
  state_.angular_acceleration_rad_s2 = (state_.angular_velocity_rad_s - w_before) / dt;
}

void Otg::step_tracking(const Vector3d& v_goal, const Vector3d& w_goal) noexcept {
  const double dt = config_.period_s;
  const auto& l = config_.limits;
  const Vector3d v_before = state_.velocity_m_s, w_before = state_.angular_velocity_rad_s;
  track_velocity(state_.velocity_m_s, state_.acceleration_m_s2, v_goal, l.max_velocity_m_s,
                 l.max_acceleration_m_s2, l.max_jerk_m_s3, dt);
  track_velocity(state_.angular_velocity_rad_s, state_.angular_acceleration_rad_s2, w_goal,
                 l.max_angular_velocity_rad_s, l.max_angular_acceleration_rad_s2,
                 l.max_angular_jerk_rad_s3, dt);
  // Trapezoidal integration of the velocity over the period.
  state_.position_m += 0.5 * (v_before + state_.velocity_m_s) * dt;
  state_.rotation =
      exp_so3(0.5 * (w_before + state_.angular_velocity_rad_s) * dt) * state_.rotation;
  if (stopping_ && v_goal.isZero() && w_goal.isZero() && state_.velocity_m_s.norm() < 1e-9 &&
      state_.angular_velocity_rad_s.norm() < 1e-9 &&
      state_.acceleration_m_s2.norm() < l.max_jerk_m_s3 * dt &&
      state_.angular_acceleration_rad_s2.norm() < l.max_angular_jerk_rad_s3 * dt) {
    state_.velocity_m_s.setZero();
    state_.angular_velocity_rad_s.setZero();
    state_.acceleration_m_s2.setZero();
    state_.angular_acceleration_rad_s2.setZero();
  }
}

}  // namespace vvs::otg
