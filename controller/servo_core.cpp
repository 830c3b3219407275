#include "controller/servo_core.hpp"

#include <cmath>
#include <cstdio>

#include "controller/kinematics/forward_kinematics.hpp"
#include "controller/kinematics/srs_ik.hpp"

namespace vvs::controller {
namespace {
constexpr double kSpeedAlarm = 0.9;  // of a joint's speed limit: brake on the path
}  // namespace

const char* to_string(State s) noexcept {
  switch (s) {
    case State::disabled:
      return "disabled";
    case State::enabling:
      return "enabling";
    case State::holding:
      return "holding";
    case State::servoing:
      return "servoing";
    case State::stopping:
      return "stopping";
    case State::fault:
      return "fault";
  }
  return "unknown";
}

const char* to_string(Fault f) noexcept {
  switch (f) {
    case Fault::none:
      return "none";
    case Fault::invalid_command:
      return "invalid_command";
    case Fault::step_limit:
      return "step_limit";
    case Fault::command_timeout:
      return "command_timeout";
    case Fault::workspace:
      return "workspace";
    case Fault::joint_limit:
      return "joint_limit";
    case Fault::ik_failed:
      return "ik_failed";
    case Fault::drive:
      return "drive";
    case Fault::not_enabled:
      return "not_enabled";
  }
  return "unknown";
}

ServoCore::ServoCore(const kin::RobotModel& model, const CoreConfig& config) noexcept
    : model_(model), config_(config), otg_(config.otg) {}

void ServoCore::set_state(State s, const char* reason) noexcept {
  if (s == out_.state) return;
  StateEvent e{out_.state, s, out_.fault, now_ns_, {}};
  std::snprintf(e.reason, sizeof e.reason, "%s", reason);
  if (!events_.push(e)) ++out_.state_events_dropped;
  out_.state = s;
  ++out_.state_changes;
}

void ServoCore::raise(Fault f, std::uint64_t sequence, const char* detail) noexcept {
  if (out_.fault != Fault::none) return;  // the first cause is the one reported
  out_.fault = f;
  out_.fault_sequence = sequence;
  std::snprintf(out_.fault_detail, sizeof out_.fault_detail, "%s", detail);
  after_stop_ = State::fault;
  if (out_.state == State::servoing || out_.state == State::holding ||
      out_.state == State::stopping) {
    otg_.stop();  // a Cartesian stop within the limits while IK can follow it
    set_state(State::stopping, detail);
  } else {
    set_state(State::fault, detail);
  }
}

void ServoCore::refuse(Fault f, std::uint64_t sequence, const char* detail) noexcept {
  ++out_.commands_refused;
  ++out_.refusals;
  out_.refusal = f;
  out_.refusal_sequence = sequence;
  std::snprintf(out_.refusal_detail, sizeof out_.refusal_detail, "%s", detail);
}

bool ServoCore::joint_rates(otg::JointRates& out) noexcept {
  // Finite differences through the tracking IK itself: the rates of the motion
  // it will command (the elbow held), not of some other inverse.
  const otg::HandState& h = otg_.state();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = h.rotation;
  pose.translation() = h.position_m;
  constexpr double kH = 1e-6;
  for (int k = 0; k < 6; ++k) {
    Eigen::Isometry3d moved = pose;
    if (k < 3) {
      moved.translation()[k] += kH;
    } else {
      moved.linear() =
          Eigen::AngleAxisd(kH, Eigen::Vector3d::Unit(k - 3)).toRotationMatrix() * pose.linear();
    }
    const kin::IkSolution s = kin::track_ik(model_, moved, q_prev_, {.dt_s = config_.otg.period_s});
    if (!kin::has_solution(s.status)) return false;
    out.rates.col(k) = (s.q - q_prev_) / kH;
  }
  for (int i = 0; i < kin::kJoints; ++i) {
    out.max_velocity[i] =
        config_.joint_limit_share * model_.limits[static_cast<std::size_t>(i)].max_velocity_rad_s;
    out.max_acceleration[i] =
        config_.max_joint_acceleration_rad_s2 > 0
            ? config_.joint_limit_share * config_.max_joint_acceleration_rad_s2
            : 1e300;
  }
  return true;
}

void ServoCore::enable_from(const kin::Joints& measured) noexcept {
  // No jump: the commanded joints, hand and trajectory start where the arm is.
  q_prev_ = measured;
  out_.q_command = measured;
  out_.qd_command.setZero();
  otg_.reset(kin::fk_tool(model_, measured));
  joint_stopping_ = false;
  out_.fault = Fault::none;
  out_.fault_sequence = 0;
  out_.fault_detail[0] = '\0';
  after_stop_ = State::holding;
  set_state(State::holding, "enabled at the measured pose");
}

void ServoCore::apply(const Command& c, std::int64_t now_ns,
                      const drives::DriveFeedback& fb) noexcept {
  now_ns_ = now_ns;
  if (c.mode == Mode::enable) {
    if (out_.state == State::disabled || out_.state == State::fault) {
      // Refused while the drives are not ready, or the arm stands where the
      // controller could not hold it without a jump (outside the limits).
      if (fb.status != drives::DriveStatus::ok || !fb.position_rad.allFinite() ||
          !model_.within_limits(fb.position_rad)) {
        const bool drives_ok = fb.status == drives::DriveStatus::ok;
        const bool finite = fb.position_rad.allFinite();
        refuse(drives_ok && finite ? Fault::joint_limit : Fault::drive, c.sequence,
               !drives_ok ? "enable refused: the drives are not ready"
               : !finite  ? "enable refused: the drives report no valid position"
                          : "enable refused: the arm stands outside the joint limits");
        return;
      }
      set_state(State::enabling, "ENABLE");
      enable_from(fb.position_rad);
    }
    out_.last_sequence = c.sequence;
    ++out_.commands_applied;
    return;
  }
  // Disabled or faulted: only an ENABLE helps, whatever else the command says; a
  // STOP is already done.
  if (out_.state == State::disabled || out_.state == State::fault) {
    if (c.mode == Mode::stop) {
      out_.last_sequence = c.sequence;
      ++out_.commands_applied;
    } else {
      refuse(Fault::not_enabled, c.sequence,
             out_.state == State::fault ? "refused: the controller is faulted; send ENABLE"
                                        : "refused: the controller is disabled; send ENABLE");
    }
    return;
  }
  const bool finite = c.delta_position_m.allFinite() && c.delta_rotation_rad.allFinite() &&
                      std::isfinite(c.image_cycle_s);
  if (!finite || (c.mode == Mode::servo && !(c.image_cycle_s > 0))) {
    ++out_.commands_refused;
    raise(Fault::invalid_command, c.sequence, "NaN, infinity or a non-positive cycle in a command");
    return;
  }
  if (c.mode == Mode::servo && (c.delta_position_m.norm() > config_.max_step_m ||
                                c.delta_rotation_rad.norm() > config_.max_step_rad)) {
    ++out_.commands_refused;
    raise(Fault::step_limit, c.sequence, "displacement per packet above the limit");
    return;
  }
  // Disabled or faulted: only an enable helps. Stopping for a fault: only another
  // stop. Stopping otherwise (watchdog, hold): anything, a servo resumes smoothly.
  // A STOP in progress is not cancelled by the next servo packet either: only an
  // ENABLE after it ends moves the arm again.
  const bool fault_stop = out_.state == State::stopping && out_.fault != Fault::none;
  const bool stop_requested = out_.state == State::stopping && after_stop_ == State::disabled;
  const bool allowed =
      out_.state == State::holding || out_.state == State::servoing ||
      (out_.state == State::stopping && (!(fault_stop || stop_requested) || c.mode == Mode::stop));
  if (!allowed) {
    refuse(Fault::not_enabled, c.sequence, "refused: a stop is in progress");
    return;
  }
  out_.last_sequence = c.sequence;
  out_.last_capture_time_ns = c.capture_time_ns;
  out_.last_applied_time_ns = now_ns;
  ++out_.commands_applied;
  switch (c.mode) {
    case Mode::servo: {
      otg::OtgPacket p;
      p.delta_position_m = c.delta_position_m;
      p.delta_rotation_rad = c.delta_rotation_rad;
      p.image_cycle_s = c.image_cycle_s;
      otg::JointRates rates;
      const bool have_rates = !joint_stopping_ && joint_rates(rates);
      otg_.command(p, otg_.time_s(), have_rates ? &rates : nullptr);
      last_packet_ns_ = now_ns;
      last_cycle_s_ = c.image_cycle_s;
      set_state(State::servoing, "SERVO");
      break;
    }
    case Mode::hold:
      otg_.stop();
      after_stop_ = State::holding;
      set_state(State::stopping, "HOLD");
      break;
    case Mode::stop:
      otg_.stop();
      if (!fault_stop) after_stop_ = State::disabled;  // a fault stop still ends in fault
      set_state(State::stopping, "STOP");
      break;
    case Mode::enable:
      break;
  }
}

void ServoCore::start_joint_stop() noexcept {
  // Every joint reaches rest at the same time, the fastest at the deceleration
  // limit: the joints keep their direction, so the hand stays near its path.
  joint_stopping_ = true;
  const double t_stop = out_.qd_command.cwiseAbs().maxCoeff() / config_.joint_deceleration_rad_s2;
  joint_deceleration_ = t_stop > 0 ? kin::Joints(out_.qd_command.cwiseAbs() / t_stop)
                                   : kin::Joints(kin::Joints::Zero());
}

void ServoCore::joint_stop_step() noexcept {
  const double dt = config_.otg.period_s;
  for (int i = 0; i < kin::kJoints; ++i) {
    double& v = out_.qd_command[i];
    const double dv = joint_deceleration_[i] * dt;
    v = v > 0 ? std::max(0.0, v - dv) : std::min(0.0, v + dv);
    const auto& l = model_.limits[static_cast<std::size_t>(i)];
    double q = out_.q_command[i] + v * dt;
    if (q > l.max_rad || q < l.min_rad) {  // never past a limit, even if braking is short
      q = std::clamp(q, l.min_rad, l.max_rad);
      v = 0;
    }
    out_.q_command[i] = q;
  }
}

const kin::Joints& ServoCore::tick(std::int64_t now_ns, const drives::DriveFeedback& fb,
                                   const Command* fresh) noexcept {
  ++out_.ticks;
  now_ns_ = now_ns;
  const bool feedback_finite = fb.position_rad.allFinite();
  if (feedback_finite) out_.q_measured = fb.position_rad;
  const bool driving = out_.state != State::disabled && out_.state != State::fault;
  if (driving && (fb.status != drives::DriveStatus::ok || !feedback_finite)) {
    raise(Fault::drive, 0,
          !feedback_finite                             ? "non-finite position from the drives"
          : fb.status == drives::DriveStatus::fault    ? "a drive reported a fault"
          : fb.status == drives::DriveStatus::bus_lost ? "drive bus lost"
                                                       : "a drive left operation while enabled");
    set_state(State::fault,
              out_.fault_detail);  // the drives are not following: nothing to decelerate
  }
  if (fresh != nullptr) apply(*fresh, now_ns, fb);

  // Watchdog: servoing, no packet within k·T and the last one delivered (or
  // k·max_image_cycle_s in any case): stop within the limits, then hold.
  const double silence_s = static_cast<double>(now_ns - last_packet_ns_) * 1e-9;
  if (out_.state == State::servoing &&
      ((silence_s > config_.watchdog_cycles * last_cycle_s_ && !otg_.delivering()) ||
       silence_s > config_.watchdog_cycles * config_.max_image_cycle_s)) {
    otg_.stop();
    after_stop_ = State::holding;
    ++out_.watchdog_stops;
    char why[64];
    std::snprintf(why, sizeof why, "watchdog: no command for %.0f ms while servoing",
                  silence_s * 1e3);
    if (out_.fault == Fault::none) {
      std::snprintf(out_.fault_detail, sizeof out_.fault_detail, "%s: stopped, holding", why);
    }
    set_state(State::stopping, why);
  }

  const bool moving = out_.state == State::holding || out_.state == State::servoing ||
                      out_.state == State::stopping;
  if (moving && joint_stopping_) {
    joint_stop_step();
    if (out_.qd_command.isZero()) set_state(after_stop_, "at rest");
  } else if (moving) {
    const otg::HandState& h = otg_.step();
    Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
    target.linear() = h.rotation;
    target.translation() = h.position_m;
    kin::IkSolution s;
    // Where a Cartesian stop begun now would end, at the stop's acceleration and
    // jerk limits: reaching the box's edge there starts that stop, so the hand
    // stays inside.
    const auto& lim = config_.otg.limits;
    const double dt = config_.otg.period_s;
    const double v = h.velocity_m_s.norm();
    const double a_stop = lim.max_acceleration_m_s2 * otg_.acceleration_scale();
    const double braking =
        otg::braking_distance(v, v > 0 ? h.acceleration_m_s2.dot(h.velocity_m_s) / v : 0.0, a_stop,
                              lim.max_jerk_m_s3, dt);
    const Eigen::Vector3d ahead =
        v > 0 ? Eigen::Vector3d(h.position_m + h.velocity_m_s / v * braking) : h.position_m;
    bool abandon = false;
    if (!config_.workspace.contains(h.position_m)) {
      raise(Fault::workspace, out_.last_sequence, "the hand would leave the workspace box");
      abandon = true;
    } else if (!config_.workspace.contains(ahead) && out_.state != State::stopping) {
      raise(Fault::workspace, out_.last_sequence, "braking at the workspace box's edge");
    }
    if (abandon) {
    } else if (s = kin::track_ik(model_, target, q_prev_, {.dt_s = config_.otg.period_s});
               !kin::has_solution(s.status)) {
      raise(s.status == kin::IkStatus::joint_limit ? Fault::joint_limit : Fault::ik_failed,
            out_.last_sequence,
            s.status == kin::IkStatus::step_limit ? "a joint would exceed its speed limit"
            : s.status == kin::IkStatus::joint_limit
                ? "no arm angle keeps the joints in their limits"
            : s.status == kin::IkStatus::unreachable ? "the target is out of reach"
                                                     : "invalid IK input");
    }
    if (!abandon && kin::has_solution(s.status) && config_.max_joint_acceleration_rad_s2 > 0) {
      // No set-point whose speed jumps: the drives could not follow it.
      const double dv_max = config_.max_joint_acceleration_rad_s2 * config_.otg.period_s;
      for (int i = 0; i < kin::kJoints; ++i) {
        const double qd = (s.q[i] - q_prev_[i]) / config_.otg.period_s;
        if (std::abs(qd - out_.qd_command[i]) > dv_max) {
          char detail[96];
          std::snprintf(detail, sizeof detail,
                        "joint %d would exceed its acceleration limit (a singularity or a "
                        "joint limit ahead)",
                        i + 1);
          raise(Fault::ik_failed, out_.last_sequence, detail);
          abandon = true;
          break;
        }
      }
    }
    if (!abandon && kin::has_solution(s.status) && out_.state != State::stopping) {
      // A joint heading for its limit: brake on the path while a Cartesian stop
      // (as long as the slower of the linear and angular ones, each joint held at
      // its speed throughout: conservative) still ends inside the limit.
      // How long each stop takes: the ramp from the acceleration along the motion
      // to full deceleration, then braking from the speed that ramp leaves.
      const double w = h.angular_velocity_rad_s.norm();
      const double al_stop = lim.max_angular_acceleration_rad_s2 * otg_.acceleration_scale();
      auto stop_time = [dt](double speed, double a0, double a_max, double j_max) noexcept {
        const double fwd = std::max(a0, 0.0);
        return (fwd + a_max) / j_max + (speed + fwd * fwd / (2 * j_max)) / a_max + 2 * dt;
      };
      const double t_stop = std::max(
          stop_time(v, v > 0 ? h.acceleration_m_s2.dot(h.velocity_m_s) / v : 0.0, a_stop,
                    lim.max_jerk_m_s3),
          stop_time(w,
                    w > 0 ? h.angular_acceleration_rad_s2.dot(h.angular_velocity_rad_s) / w : 0.0,
                    al_stop, lim.max_angular_jerk_rad_s3));
      for (int i = 0; i < kin::kJoints; ++i) {
        const auto& l = model_.limits[static_cast<std::size_t>(i)];
        const double qd = (s.q[i] - q_prev_[i]) / dt;
        const double room = qd > 0 ? l.max_rad - s.q[i] : s.q[i] - l.min_rad;
        char detail[96];
        if (std::abs(qd) * t_stop >= room) {
          std::snprintf(detail, sizeof detail, "braking on the path before joint %d's limit",
                        i + 1);
          raise(Fault::joint_limit, out_.last_sequence, detail);
          break;
        }
        // The generator keeps the joints within 0.8 of their speed limits at each
        // command; faster than 0.9 means the rates change within a cycle (a
        // singularity ahead): brake on the path while the IK can still follow.
        if (std::abs(qd) > kSpeedAlarm * l.max_velocity_rad_s) {
          std::snprintf(detail, sizeof detail,
                        "braking on the path: joint %d near its speed limit (a singularity ahead)",
                        i + 1);
          raise(Fault::ik_failed, out_.last_sequence, detail);
          break;
        }
      }
    }
    if (abandon || !kin::has_solution(s.status)) {
      // The Cartesian path is abandoned: decelerate the joints from where they go.
      start_joint_stop();
      joint_stop_step();
    } else {
      out_.qd_command = (s.q - q_prev_) / config_.otg.period_s;
      out_.q_command = s.q;
      if (out_.state == State::stopping && otg_.at_rest()) set_state(after_stop_, "at rest");
    }
  }
  if (out_.state == State::disabled || out_.state == State::fault) {
    // Drives out: the set-point follows the arm, so enabling starts where it is.
    // Drives powered: hold the set-point (where a stop ended, or the first
    // measurement) and never chase the arm, which would leave it no stiffness.
    // A finite value only, ever.
    if (feedback_finite && (fb.status != drives::DriveStatus::ok || !have_setpoint_)) {
      out_.q_command = fb.position_rad;
      have_setpoint_ = true;
    }
    out_.qd_command.setZero();
  } else {
    have_setpoint_ = true;
  }
  q_prev_ = out_.q_command;
  const Eigen::Isometry3d hand = kin::fk_tool(model_, out_.q_command);
  out_.hand_position_m = hand.translation();
  out_.hand_orientation = Eigen::Quaterniond(hand.linear());
  return out_.q_command;
}

}  // namespace vvs::controller
