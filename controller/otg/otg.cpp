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

Vector3d log_so3(const Eigen::Matrix3d& r) noexcept {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

Vector3d clamp_norm(const Vector3d& v, double max) noexcept {
  const double n = v.norm();
  return n > max && n > 0 ? Vector3d(v * (max / n)) : v;
}

Twist twist(const Vector3d& v, const Vector3d& w) noexcept {
  Twist t;
  t << v, w;
  return t;
}

// The largest speed from which a stop at a_max and j_max, starting with no
// acceleration, ends within d: below a_max²/j_max the deceleration never
// saturates (d = v·sqrt(v/j)), above it d = v²/(2a) + v·a/(2j).
double stoppable_speed(double d, double a_max, double j_max) noexcept {
  const double v = std::cbrt(d * d * j_max);
  if (v <= a_max * a_max / j_max) return v;
  const double h = a_max / (2 * j_max);
  return a_max * (std::sqrt(h * h + 2 * d / a_max) - h);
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
  // The speed limit caps growth only: a stop never steps the speed down.
  const Vector3d v_next = v + 0.5 * (a + a_next) * dt;
  v = clamp_norm(v_next, std::max(v_max, v.norm()));
  a = a_next;
}

// The share of the Cartesian acceleration limits the joints allow (≤ 1): a
// conservative bound, each joint's rate rows against the full limits.
double joint_acceleration_scale(const JointRates& j, const OtgLimits& l) noexcept {
  double s = 1.0;
  for (int i = 0; i < 7; ++i) {
    const double need = j.rates.row(i).head<3>().norm() * l.max_acceleration_m_s2 +
                        j.rates.row(i).tail<3>().norm() * l.max_angular_acceleration_rad_s2;
    if (need > j.max_acceleration[i]) s = std::min(s, j.max_acceleration[i] / need);
  }
  return s;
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

bool paper_segment_fits(const Vector3d& dp, const Vector3d& dof, const Vector3d& v0,
                        const Vector3d& w0, double T, const OtgConfig& c,
                        const JointRates* joints) noexcept {
  const auto& l = c.limits;
  constexpr double kTol = 1 + 1e-9;
  // The blend's speed is a convex combination of v0 and v1 and its acceleration
  // (v1 - v0)·β'(t) peaks at 4|v1 - v0|/T: the end points bound the whole segment.
  const Vector3d v1 = paper_end_velocity(dp, v0, T, c.period_s);
  const Vector3d w1 = paper_end_velocity(dof, w0, T, c.period_s);
  if (v1.norm() > l.max_velocity_m_s * kTol) return false;
  if (w1.norm() > l.max_angular_velocity_rad_s * kTol) return false;
  if (4 * (v1 - v0).norm() / T > l.max_acceleration_m_s2 * kTol) return false;
  if (4 * (w1 - w0).norm() / T > l.max_angular_acceleration_rad_s2 * kTol) return false;
  if (joints != nullptr) {
    const JointVector qd = joints->rates * twist(v1, w1);
    const JointVector qdd = joints->rates * twist(v1 - v0, w1 - w0) * (4 / T);
    for (int i = 0; i < 7; ++i) {
      if (std::abs(qd[i]) > joints->max_velocity[i] * kTol) return false;
      if (std::abs(qdd[i]) > joints->max_acceleration[i] * kTol) return false;
    }
  }
  return true;
}

double braking_distance(double v, double a0, double a_max, double j_max, double dt) noexcept {
  // Conservative: the speed the forward acceleration still adds, held over the
  // ramp to full deceleration, then braking at a_max; two periods of delay.
  const double fwd = std::max(a0, 0.0);
  const double v_peak = v + fwd * fwd / (2 * j_max);
  return v_peak * ((fwd + a_max) / j_max + 2 * dt) + v_peak * v_peak / (2 * a_max);
}

void Otg::reset(const Eigen::Isometry3d& pose, const Vector3d& velocity_m_s,
                const Vector3d& angular_velocity_rad_s) noexcept {
  state_ = HandState{};
  state_.position_m = pose.translation();
  state_.rotation = pose.linear();
  state_.velocity_m_s = velocity_m_s;
  state_.angular_velocity_rad_s = angular_velocity_rad_s;
  target_position_ = state_.position_m;
  target_rotation_ = state_.rotation;
  // A moving start behaves like a segment already running at that velocity.
  active_ = !velocity_m_s.isZero() || !angular_velocity_rad_s.isZero();
  segment_cycle_s_ = config_.period_s;
  segment_t_s_ = 2 * segment_cycle_s_;  // delivered: constant velocity from here
  p0_ = state_.position_m - velocity_m_s * segment_t_s_;
  v0_ = v1_ = velocity_m_s;
  w0_ = w1_ = angular_velocity_rad_s;
  theta_ = angular_velocity_rad_s * segment_t_s_;
  stopping_ = false;
  period_estimate_s_ = 0.0;
  last_packet_s_ = -1.0;
  stream_packets_ = 0;
  have_joints_ = false;
  acceleration_scale_ = 1.0;
  limited_ = config_.mode == OtgMode::project;
}

bool Otg::at_rest() const noexcept {
  return !active_ ||
         ((stopping_ || !delivering()) && state_.velocity_m_s.isZero(1e-12) &&
          state_.angular_velocity_rad_s.isZero(1e-12) && state_.acceleration_m_s2.isZero(1e-12) &&
          state_.angular_acceleration_rad_s2.isZero(1e-12));
}

Vector3d Otg::remaining_position_m() const noexcept {
  return target_position_ - state_.position_m;
}

Vector3d Otg::remaining_rotation_rad() const noexcept {
  return log_so3(target_rotation_ * state_.rotation.transpose());
}

bool Otg::delivering() const noexcept {
  if (!active_ || stopping_) return false;
  if (!limited_) return segment_t_s_ < segment_cycle_s_ + config_.period_s - 1e-9;
  return !state_.velocity_m_s.isZero(0) || !state_.angular_velocity_rad_s.isZero(0) ||
         !remaining_position_m().isZero(0) || !remaining_rotation_rad().isZero(0);
}

void Otg::command(const OtgPacket& pk, double now_s, const JointRates* joints) noexcept {
  const double dt = config_.period_s;
  if (stopping_ || !active_) {
    // A new stream: it adds up from where the hand is now.
    target_position_ = state_.position_m;
    target_rotation_ = state_.rotation;
    stream_packets_ = 0;
    last_packet_s_ = -1.0;  // T̂ starts again from this stream's T
  }
  ++stream_packets_;
  target_position_ += pk.delta_position_m;
  target_rotation_ = exp_so3(pk.delta_rotation_rad) * target_rotation_;
  stopping_ = false;
  active_ = true;
  have_joints_ = joints != nullptr;
  if (have_joints_) joints_ = *joints;
  acceleration_scale_ = have_joints_ ? joint_acceleration_scale(joints_, config_.limits) : 1.0;
  // The period estimate follows the real arrivals, bounded to ±50 % of the
  // sender's own T so one outlier cannot swing it.
  const double T = pk.image_cycle_s;
  if (last_packet_s_ < 0 || period_estimate_s_ <= 0) {
    period_estimate_s_ = T;
  } else {
    const double measured = std::clamp(now_s - last_packet_s_, 0.5 * T, 1.5 * T);
    period_estimate_s_ += config_.period_smoothing * (measured - period_estimate_s_);
  }
  last_packet_s_ = now_s;
  v_ff_ = pk.delta_position_m / std::max(period_estimate_s_, dt);
  w_ff_ = pk.delta_rotation_rad / std::max(period_estimate_s_, dt);
  limited_ = config_.mode == OtgMode::project;
  if (config_.mode == OtgMode::paper) {
    const Vector3d dp = remaining_position_m(), dof = remaining_rotation_rad();
    if (!paper_segment_fits(dp, dof, state_.velocity_m_s, state_.angular_velocity_rad_s, T, config_,
                            joints)) {
      limited_ = true;  // this segment is the limited generator's
      return;
    }
    segment_t_s_ = 0.0;
    segment_cycle_s_ = T;
    p0_ = state_.position_m;
    v0_ = state_.velocity_m_s;
    w0_ = state_.angular_velocity_rad_s;
    v1_ = paper_end_velocity(dp, v0_, T, dt);
    w1_ = paper_end_velocity(dof, w0_, T, dt);
    theta_.setZero();
  }
}

void Otg::stop() noexcept {
  if (!active_ || stopping_) return;
  stopping_ = true;
  // Path-maintaining braking: only the acceleration along the motion is kept, so
  // the brake stays on the straight continuation of the motion. In project mode
  // this is the one place the acceleration may step (by at most its limit): at
  // the jerk limit alone, a stop begun in a turn would leave the line by about
  // a⊥³/j², millimetres with low jerk limits.
  // A deceleration the jerk limit could not ramp out before the speed reaches zero
  // is cut to the one that ends exactly there: a stop never reverses the motion.
  auto along = [](const Vector3d& v, Vector3d& a, double j_max) noexcept {
    const double n = v.norm();
    if (!(n > 0)) {
      a.setZero();
      return;
    }
    const Vector3d u = v / n;
    a = u * std::max(a.dot(u), -std::sqrt(2 * j_max * n));
  };
  along(state_.velocity_m_s, state_.acceleration_m_s2, config_.limits.max_jerk_m_s3);
  along(state_.angular_velocity_rad_s, state_.angular_acceleration_rad_s2,
        config_.limits.max_angular_jerk_rad_s3);
}

const HandState& Otg::step() noexcept {
  time_s_ += config_.period_s;
  if (!active_) return state_;
  if (stopping_) {
    step_stop();
  } else if (!limited_) {
    step_paper();
  } else {
    step_project();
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

void Otg::step_project() noexcept {
  const double dt = config_.period_s;
  const auto& l = config_.limits;
  const double a_max = l.max_acceleration_m_s2 * acceleration_scale_;
  const double al_max = l.max_angular_acceleration_rad_s2 * acceleration_scale_;
  Vector3d v_goal, w_goal;
  goal_twist(a_max, al_max, v_goal, w_goal);
  scale_to_limits(v_goal, w_goal);
  const Vector3d v_before = state_.velocity_m_s, w_before = state_.angular_velocity_rad_s;
  track_velocity(state_.velocity_m_s, state_.acceleration_m_s2, v_goal, l.max_velocity_m_s, a_max,
                 l.max_jerk_m_s3, dt);
  track_velocity(state_.angular_velocity_rad_s, state_.angular_acceleration_rad_s2, w_goal,
                 l.max_angular_velocity_rad_s, al_max, l.max_angular_jerk_rad_s3, dt);
  // Trapezoidal integration of the velocity over the period.
  state_.position_m += 0.5 * (v_before + state_.velocity_m_s) * dt;
  state_.rotation =
      exp_so3(0.5 * (w_before + state_.angular_velocity_rad_s) * dt) * state_.rotation;
  snap_when_settled();
}

// Feed-forward of the packet's velocity Δ/T̂, and feedback on the remaining
// displacement against what the feed-forward still delivers: a steady stream
// moves at a steady speed, and when packets stop the hand settles on their sum.
// In a stream, a command may come up to half a period late (the jitter the
// paper allows for; at most kLateS): until then the feed-forward goes on, the
// hand passing the target as planned, and only then settles on it. The first
// command of a stream (a single one) goes straight for its target.
void Otg::goal_twist(double a_max, double al_max, Vector3d& v_goal,
                     Vector3d& w_goal) const noexcept {
  constexpr double kLateS = 0.05;
  const double dt = config_.period_s;
  const auto& l = config_.limits;
  const double T = std::max(period_estimate_s_, dt);
  const double since = time_s_ - last_packet_s_ - dt;
  const bool due = stream_packets_ > 1 && since < T + std::min(0.5 * T, kLateS);
  const Vector3d r = remaining_position_m(), ro = remaining_rotation_rad();
  if (due) {
    // The feedback's time constant: the sender's period, but never shorter than
    // the jerk-limited tracking can follow without overshooting (3 ramps to full
    // acceleration).
    const double tau = std::max({T, 3 * a_max / l.max_jerk_m_s3, 10 * dt});
    const double left = T - since;
    v_goal = v_ff_ + (r - v_ff_ * left) / tau;
    w_goal = w_ff_ + (ro - w_ff_ * left) / tau;
    return;
  }
  // Overdue: straight at the target, at the speed from which a stop at half the
  // acceleration limit and a quarter of the jerk limit still ends on it (the rest
  // leaves the jerk-limited tracking room to follow without passing it), and
  // close to it within two periods.
  auto settle = [dt](const Vector3d& rem, double a, double j) noexcept {
    const double d = rem.norm();
    return d > 0 ? Vector3d(rem / d * std::min(stoppable_speed(d, 0.5 * a, 0.25 * j), d / (2 * dt)))
                 : Vector3d::Zero();
  };
  v_goal = settle(r, a_max, l.max_jerk_m_s3);
  w_goal = settle(ro, al_max, l.max_angular_jerk_rad_s3);
}

// One scale for the whole twist (its direction kept, linear and angular
// synchronised): the speed caps and the joints' speeds.
void Otg::scale_to_limits(Vector3d& v_goal, Vector3d& w_goal) const noexcept {
  const auto& l = config_.limits;
  const double v_cap = l.max_velocity_m_s, w_cap = l.max_angular_velocity_rad_s;
  double s = 1.0;
  if (v_goal.norm() > v_cap) s = v_cap / v_goal.norm();
  if (w_goal.norm() > w_cap) s = std::min(s, w_cap / w_goal.norm());
  if (have_joints_) {
    const JointVector qd = joints_.rates * twist(v_goal, w_goal);
    for (int i = 0; i < 7; ++i) {
      if (std::abs(qd[i]) > joints_.max_velocity[i])
        s = std::min(s, joints_.max_velocity[i] / std::abs(qd[i]));
    }
  }
  v_goal *= s;
  w_goal *= s;
}

// Settled: within 10 nm (nrad) of the target and all but still; the last step
// onto it is far below what any drive resolves, and within the jerk limit.
void Otg::snap_when_settled() noexcept {
  const double dt = config_.period_s;
  const auto& l = config_.limits;
  if (remaining_position_m().norm() < 1e-8 && remaining_rotation_rad().norm() < 1e-8 &&
      state_.velocity_m_s.norm() < 1e-6 && state_.angular_velocity_rad_s.norm() < 1e-6 &&
      state_.acceleration_m_s2.norm() < l.max_jerk_m_s3 * dt &&
      state_.angular_acceleration_rad_s2.norm() < l.max_angular_jerk_rad_s3 * dt) {
    state_.position_m = target_position_;
    state_.rotation = target_rotation_;
    state_.velocity_m_s.setZero();
    state_.angular_velocity_rad_s.setZero();
    state_.acceleration_m_s2.setZero();
    state_.angular_acceleration_rad_s2.setZero();
  }
}

void Otg::step_stop() noexcept {
  const double dt = config_.period_s;
  const auto& l = config_.limits;
  const Vector3d v_before = state_.velocity_m_s, w_before = state_.angular_velocity_rad_s;
  track_velocity(state_.velocity_m_s, state_.acceleration_m_s2, Vector3d::Zero(),
                 l.max_velocity_m_s, l.max_acceleration_m_s2 * acceleration_scale_, l.max_jerk_m_s3,
                 dt);
  track_velocity(state_.angular_velocity_rad_s, state_.angular_acceleration_rad_s2,
                 Vector3d::Zero(), l.max_angular_velocity_rad_s,
                 l.max_angular_acceleration_rad_s2 * acceleration_scale_, l.max_angular_jerk_rad_s3,
                 dt);
  state_.position_m += 0.5 * (v_before + state_.velocity_m_s) * dt;
  state_.rotation =
      exp_so3(0.5 * (w_before + state_.angular_velocity_rad_s) * dt) * state_.rotation;
  if (state_.velocity_m_s.norm() < 1e-9 && state_.angular_velocity_rad_s.norm() < 1e-9 &&
      state_.acceleration_m_s2.norm() < l.max_jerk_m_s3 * dt &&
      state_.angular_acceleration_rad_s2.norm() < l.max_angular_jerk_rad_s3 * dt) {
    state_.velocity_m_s.setZero();
    state_.angular_velocity_rad_s.setZero();
    state_.acceleration_m_s2.setZero();
    state_.angular_acceleration_rad_s2.setZero();
  }
}

}  // namespace vvs::otg
