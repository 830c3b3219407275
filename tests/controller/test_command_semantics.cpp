// What a command does to the arm (docs/protocol.md, "What a command does to the
// arm"), as properties of the whole tick (supervisor, generator, IK, limits) in
// virtual time on loopback drives: random valid sessions from random start poses
// in both OTG modes, and one test per case an independent sender found.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "common/units.hpp"
#include "controller/servo_core.hpp"
#include "support/core_fixture.hpp"

namespace {

using Eigen::Vector3d;
using vvs::controller::CoreConfig;
using vvs::controller::Fault;
using vvs::controller::Mode;
using vvs::controller::State;
using vvs::otg::OtgMode;

// The shipped configuration's limits (bringup/config/servo-controller.yaml).
CoreConfig shipped(OtgMode mode) {
  CoreConfig c;
  c.otg.mode = mode;
  c.otg.period_s = 0.001;
  c.otg.limits = {
      0.25, 2.0, 50.0, 60 * vvs::kRadPerDeg, 450 * vvs::kRadPerDeg, 11'000 * vvs::kRadPerDeg};
  c.max_step_m = 0.020;
  c.max_step_rad = 5 * vvs::kRadPerDeg;
  c.watchdog_cycles = 3;
  c.max_image_cycle_s = 0.2;
  c.joint_deceleration_rad_s2 = 300 * vvs::kRadPerDeg;
  c.max_joint_acceleration_rad_s2 = 3000 * vvs::kRadPerDeg;
  return c;
}

double braking(const CoreConfig& c, double v, double a0) {
  const auto& l = c.otg.limits;
  return vvs::otg::braking_distance(v, a0, l.max_acceleration_m_s2, l.max_jerk_m_s3,
                                    c.otg.period_s);
}

double rotation_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

// Everything one session measured against its bounds (lengths in m).
struct Figures {
  double stop_deviation = 0;      // largest distance from a stop's straight line
  double stream_sum_error = 0;    // |closest approach - sum| / |sum|, streams ended by silence
  double overshoot_to_bound = 0;  // largest overshoot / its documented bound
  double single_overshoot = 0;    // silence after one command: passed the target by
  int cut_by_watchdog = 0;        // settling cut short by the watchdog's hard limit
};

// Follows the session tick by tick: checks every limit, keeps the target the
// commands add up to, and the stops' straight lines.
class Observer {
 public:
  Observer(vvs::test::CoreRig& rig, const CoreConfig& c) : rig_(rig), c_(c) {
    const auto& s = rig.core.state();
    p_.assign(3, s.hand_position_m);
    r_.assign(2, s.hand_orientation);
    q_.assign(3, s.q_command);
  }

  // A command about to be taken (the state before it decides a new stream).
  void command(const vvs::controller::Command& cmd) {
    const auto& s = rig_.core.state();
    if (cmd.mode == Mode::servo) {
      if (s.state != State::servoing) {
        target_p_ = s.hand_position_m;
        target_r_ = s.hand_orientation;
        sum_ = 0;
      }
      target_p_ += cmd.delta_position_m;
      const double a = cmd.delta_rotation_rad.norm();
      if (a > 0)
        target_r_ =
            Eigen::Quaterniond(Eigen::AngleAxisd(a, cmd.delta_rotation_rad / a)) * target_r_;
      sum_ += cmd.delta_position_m.norm();
      last_servo_tick_ = tick_;
      last_cycle_s_ = cmd.image_cycle_s;
      closest_ = 1e9;
    }
  }

  // After each tick: the limits, and the stop lines.
  void after_tick() {
    const auto& s = rig_.core.state();
    const double dt = c_.otg.period_s;
    ASSERT_EQ(s.fault, Fault::none) << s.fault_detail;
    ASSERT_TRUE(s.q_command.allFinite());
    const auto& m = rig_.core.model();
    ASSERT_TRUE(m.within_limits(s.q_command));
    for (int i = 0; i < vvs::kin::kJoints; ++i) {
      const double qd = (s.q_command[i] - q_[2][i]) / dt;
      const double qd_prev = (q_[2][i] - q_[1][i]) / dt;
      ASSERT_LE(std::abs(qd), m.limits[static_cast<std::size_t>(i)].max_velocity_rad_s * 1.000001)
          << "joint " << i + 1;
      ASSERT_LE(std::abs(qd - qd_prev) / dt, c_.max_joint_acceleration_rad_s2 * 1.000001)
          << "joint " << i + 1;
    }
    const Vector3d v = (s.hand_position_m - p_[2]) / dt, v_prev = (p_[2] - p_[1]) / dt,
                   v_prev2 = (p_[1] - p_[0]) / dt;
    const Vector3d a = (v - v_prev) / dt, a_prev = (v_prev - v_prev2) / dt;
    const auto& l = c_.otg.limits;
    ASSERT_LE(v.norm(), l.max_velocity_m_s * 1.000001 + 1e-9);
    ASSERT_LE(a.norm(), l.max_acceleration_m_s2 * 1.0001 + 1e-5);
    // Project mode's jerk limit, except where a stop drops the acceleration across
    // the motion at once (by at most its limit).
    const bool stop_starts = s.state == State::stopping && !stopping_;
    if (c_.otg.mode == OtgMode::project && ticks_ > 3) {
      ASSERT_LE(
          (a - a_prev).norm() / dt,
          (stop_starts || stop_began_ ? l.max_acceleration_m_s2 / dt : l.max_jerk_m_s3) * 1.0001 +
              1e-2);
    }
    stop_began_ = stop_starts;
    const double w = rotation_between(s.hand_orientation, r_[1]) / dt;
    ASSERT_LE(w, l.max_angular_velocity_rad_s * 1.000001 + 1e-9);
    // A stop begins: its line is the present direction of motion.
    if (s.state == State::stopping && !stopping_) {
      stop_tick_ = tick_;
      stop_speed_ = v_prev.norm();
      stop_p_ = p_[2];
      stop_u_ = v_prev.norm() > 1e-9 ? Vector3d(v_prev.normalized()) : Vector3d::Zero();
      stopping_ = true;
    }
    if (s.state != State::stopping) stopping_ = false;
    if (stopping_) {
      const Vector3d d = s.hand_position_m - stop_p_;
      figures.stop_deviation =
          std::max(figures.stop_deviation, (d - d.dot(stop_u_) * stop_u_).norm());
    }
    if (last_servo_tick_ >= 0) {
      const double e = (s.hand_position_m - target_p_).norm();
      if (e < closest_) {
        closest_ = e;
        closest_speed_ = v.norm();
        closest_tick_ = tick_;
      }
    }
    p_ = {p_[1], p_[2], s.hand_position_m};
    r_ = {r_[1], s.hand_orientation};
    q_ = {q_[1], q_[2], s.q_command};
    ++tick_;
    ++ticks_;
  }

  Figures figures;
  Vector3d target_p_ = Vector3d::Zero();
  Eigen::Quaterniond target_r_ = Eigen::Quaterniond::Identity();
  double sum_ = 0;
  long last_servo_tick_ = -1;
  double last_cycle_s_ = 0.01;
  double closest_ = 1e9, closest_speed_ = 0;
  long closest_tick_ = 0;
  long tick_ = 0;
  long stop_tick_ = -1;  // the last stop's first tick, and the speed it braked from
  double stop_speed_ = 0;

 private:
  vvs::test::CoreRig& rig_;
  CoreConfig c_;
  std::vector<Vector3d> p_;
  std::vector<Eigen::Quaterniond> r_;
  std::vector<vvs::kin::Joints> q_;
  bool stopping_ = false, stop_began_ = false;
  Vector3d stop_p_ = Vector3d::Zero(), stop_u_ = Vector3d::Zero();
  long ticks_ = 0;
};

struct Arrival {
  long tick = 0;
  vvs::controller::Command command;
};

enum class Ending { silence, hold, stop };

// One random valid session: steps up to the per-packet limits (the session's
// total kept to a path that stays reachable, away from joint limits and
// singularities from the start poses drawn), T within its limits, arrival jitter
// up to ±50 %, bursts, gaps, silences the watchdog ends, then silence, HOLD or
// STOP. Returns what it measured; fails the test where a property breaks.
Figures run_session(unsigned seed, OtgMode mode, bool trace = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  const CoreConfig c = shipped(mode);
  vvs::kin::Joints start = vvs::test::comfortable_joints();
  for (int i = 0; i < vvs::kin::kJoints; ++i) start[i] += 0.3 * u(rng);
  vvs::test::CoreRig rig(c, start);
  rig.send(Mode::enable);
  for (int k = 0; k < 5; ++k) rig.tick();
  Observer obs(rig, c);

  // T: mostly 5-40 ms, sometimes as short as 1 ms or as long as 200 ms.
  const double pick = u01(rng);
  const double T0 = pick < 0.7   ? 0.005 + 0.035 * u01(rng)
                    : pick < 0.9 ? 0.001 + 0.004 * u01(rng)
                                 : 0.040 + 0.160 * u01(rng);
  const bool big = u01(rng) < 0.2;  // a few steps up to the per-packet limit
  const int n = big ? 1 + static_cast<int>(rng() % 3) : 1 + static_cast<int>(rng() % 30);
  const double step = big ? c.max_step_m : std::min(0.002, 0.06 / n);
  const double turn = big ? c.max_step_rad : std::min(0.5 * vvs::kRadPerDeg, 0.25 / n);
  std::vector<Arrival> plan;
  long t = 0;
  int silences = 0;
  for (int i = 0; i < n; ++i) {
    const double T = std::clamp(T0 * (1 + 0.2 * u(rng)), 0.001, 0.2);
    Vector3d dir(u(rng), u(rng), u(rng));
    Vector3d axis(u(rng), u(rng), u(rng));
    auto cmd = rig.make(Mode::servo, dir.normalized() * step * u01(rng),
                        axis.normalized() * turn * u01(rng), T);
    plan.push_back({t, cmd});
    const double r = u01(rng);
    double gap = T * (1 + 0.5 * u(rng));
    if (r < 0.1) gap = 0;                                // a burst: same tick
    if (r > 0.95) gap *= 2;                              // a lost packet
    if (r > 0.98 && silences++ < 1) gap = 4 * T + 0.05;  // the watchdog ends the stream
    t += static_cast<long>(std::floor(gap / c.otg.period_s));
  }
  const double end_pick = u01(rng);
  const Ending ending = end_pick < 0.6   ? Ending::silence
                        : end_pick < 0.8 ? Ending::hold
                                         : Ending::stop;
  const double T_last = plan.back().command.image_cycle_s;
  if (ending != Ending::silence) {
    const long at =
        plan.back().tick + 1 + static_cast<long>(2 * T_last * u01(rng) / c.otg.period_s);
    plan.push_back({at, rig.make(ending == Ending::hold ? Mode::hold : Mode::stop)});
  }

  std::size_t next = 0;
  long k = 0;
  Vector3d hold_p = Vector3d::Zero(), hold_v = Vector3d::Zero();
  Vector3d p1 = rig.core.state().hand_position_m;
  const long limit = plan.back().tick + 6000;
  for (; k < limit; ++k) {
    const vvs::controller::Command* last = nullptr;
    while (next < plan.size() && plan[next].tick <= k) {
      const auto& cmd = plan[next].command;
      // Several in one period: the earlier ones are taken first, in order.
      if (last != nullptr) rig.core.receive(*last, rig.now_ns, rig.feedback);
      obs.command(cmd);
      if (cmd.mode != Mode::servo) {
        hold_p = rig.core.state().hand_position_m;
        hold_v = (hold_p - p1) / c.otg.period_s;
      }
      last = &cmd;
      ++next;
    }
    p1 = rig.core.state().hand_position_m;
    rig.tick(last);
    obs.after_tick();
    if (trace) {
      const auto& ts = rig.core.state();
      std::printf("%ld %s%s x=%.6f y=%.6f z=%.6f target_err=%.6f mm\n", k,
                  vvs::controller::to_string(ts.state), last ? " cmd" : "",
                  ts.hand_position_m.x() * 1e3, ts.hand_position_m.y() * 1e3,
                  ts.hand_position_m.z() * 1e3, (ts.hand_position_m - obs.target_p_).norm() * 1e3);
    }
    if (::testing::Test::HasFatalFailure()) {
      ADD_FAILURE() << "seed " << seed << " mode " << static_cast<int>(mode) << " tick " << k;
      return obs.figures;
    }
    const auto& s = rig.core.state();
    if (next == plan.size() && (s.state == State::holding || s.state == State::disabled) &&
        s.qd_command.isZero(0))
      break;
  }
  const auto& s = rig.core.state();
  EXPECT_TRUE(s.state == State::holding || s.state == State::disabled)
      << "seed " << seed << ": not at rest after the session";
  EXPECT_EQ(s.state == State::disabled, ending == Ending::stop) << "seed " << seed;
  Figures f = obs.figures;
  const auto& l = c.otg.limits;
  const double dt = c.otg.period_s;
  const Vector3d end = s.hand_position_m;
  if (ending == Ending::silence) {
    // The hand reached the sum (passing it within a tick's travel), then passed it
    // by no more than the documented bound.
    const double sum_error = std::max(0.0, obs.closest_ - obs.closest_speed_ * dt);
    EXPECT_LE(sum_error, 0.01 * obs.sum_ + 1e-6) << "seed " << seed;
    if (obs.sum_ > 1e-4) f.stream_sum_error = sum_error / obs.sum_;
    const double v = obs.closest_speed_;
    const double reached_s = static_cast<double>(obs.closest_tick_ - obs.last_servo_tick_) * dt;
    const double bound =
        mode == OtgMode::paper
            ? v * std::max(0.0, c.watchdog_cycles * obs.last_cycle_s_ - reached_s + 2 * dt) +
                  braking(c, v, 0) + 1e-6
            : braking(c, l.max_velocity_m_s, l.max_acceleration_m_s2) + 1e-6;
    const double over = (end - obs.target_p_).norm();
    EXPECT_LE(over, bound) << "seed " << seed << " v " << v;
    // Project mode rests on the sum, unless the watchdog's hard limit (k times the
    // longest image cycle after the last command) cut its settling short.
    const bool cut = obs.stop_tick_ >= 0 && obs.stop_speed_ > 1e-6 &&
                     static_cast<double>(obs.stop_tick_ - obs.last_servo_tick_) * dt >=
                         c.watchdog_cycles * c.max_image_cycle_s - dt;
    if (mode == OtgMode::project && !cut) {
      EXPECT_LT(over, 1e-6) << "seed " << seed << ": project mode rests on the sum";
    }
    if (cut) ++f.cut_by_watchdog;
    f.overshoot_to_bound = over / bound;
    if (n == 1) f.single_overshoot = over;
  } else {
    // Braking from the tick that took it, on the line of motion. The speed and the
    // acceleration along the motion are those of the last tick, by finite
    // differences: where the motion turns at low speed the acceleration along it
    // is not seen that way, so the bound takes the largest, ā.
    const double v = hold_v.norm() + l.max_acceleration_m_s2 * dt;
    const double bound = braking(c, v, l.max_acceleration_m_s2) + v * dt + 1e-6;
    const double travel = (end - hold_p).norm();
    EXPECT_LE(travel, bound) << "seed " << seed;
    f.overshoot_to_bound = travel / bound;
  }
  EXPECT_LE(f.stop_deviation, 0.5e-3) << "seed " << seed;
  return f;
}

TEST(CommandSemantics, TenThousandRandomValidSessionsKeepEveryPromise) {
  // VVS_SEMANTICS_SEED=N runs that session alone, printing every tick.
  if (const char* one = std::getenv("VVS_SEMANTICS_SEED")) {
    const auto seed = static_cast<unsigned>(std::atoi(one));
    run_session(seed, seed % 2 ? OtgMode::paper : OtgMode::project, true);
    return;
  }
  Figures worst[2];
  int sessions = 0;
  for (unsigned seed = 1; seed <= 10'000; ++seed) {
    const OtgMode mode = seed % 2 ? OtgMode::paper : OtgMode::project;
    const Figures f = run_session(seed, mode);
    if (HasFailure()) return;
    auto& w = worst[mode == OtgMode::paper ? 0 : 1];
    w.stop_deviation = std::max(w.stop_deviation, f.stop_deviation);
    w.stream_sum_error = std::max(w.stream_sum_error, f.stream_sum_error);
    w.overshoot_to_bound = std::max(w.overshoot_to_bound, f.overshoot_to_bound);
    w.single_overshoot = std::max(w.single_overshoot, f.single_overshoot);
    w.cut_by_watchdog += f.cut_by_watchdog;
    ++sessions;
  }
  for (int m = 0; m < 2; ++m) {
    std::printf(
        "%s: %d sessions; largest stop deviation %.4f mm, stream-sum error %.4f %%, "
        "overshoot / bound %.3f, overshoot after one command %.3f mm, settling cut by the "
        "watchdog's limit %d\n",
        m == 0 ? "paper" : "project", sessions / 2, worst[m].stop_deviation * 1e3,
        worst[m].stream_sum_error * 100, worst[m].overshoot_to_bound,
        worst[m].single_overshoot * 1e3, worst[m].cut_by_watchdog);
  }
}

}  // namespace

namespace {

// One scripted session from rest at the comfortable pose: SERVO commands at the
// given ticks, then silence (or the given final mode), until the arm rests.
struct Outcome {
  Vector3d moved = Vector3d::Zero();  // final rest - start
  Vector3d sum = Vector3d::Zero();    // what the commands added up to
  bool fault = false;
  State end = State::disabled;
  double peak_speed = 0;
  double furthest = 0;  // the largest progress along the commands' direction
};

Outcome script(OtgMode mode, const Vector3d& dp, double T, int count, int every_ticks,
               Mode last = Mode::servo) {
  const CoreConfig c = shipped(mode);
  vvs::test::CoreRig rig(c);
  rig.send(Mode::enable);
  const Vector3d p0 = rig.core.state().hand_position_m;
  Outcome o;
  Vector3d p_prev = p0;
  for (int k = 0; k < 20'000; ++k) {
    const bool servo = k % every_ticks == 0 && k / every_ticks < count;
    const bool final = last != Mode::servo && k == count * every_ticks;
    vvs::controller::Command cmd;
    if (servo) {
      cmd = rig.make(Mode::servo, dp, Vector3d::Zero(), T);
      o.sum += dp;
    } else if (final) {
      cmd = rig.make(last);
    }
    const auto& s = servo || final ? rig.tick(&cmd) : rig.tick();
    o.fault = o.fault || s.fault != Fault::none;
    o.peak_speed = std::max(o.peak_speed, (s.hand_position_m - p_prev).norm() / c.otg.period_s);
    o.furthest = std::max(o.furthest, (s.hand_position_m - p0).dot(dp.normalized()));
    p_prev = s.hand_position_m;
    if (k > count * every_ticks && (s.state == State::holding || s.state == State::disabled) &&
        s.qd_command.isZero(0))
      break;
  }
  o.moved = rig.core.state().hand_position_m - p0;
  o.end = rig.core.state().state;
  return o;
}

// The documented bound after silence, paper mode, from the configuration alone.
double paper_silence_bound(const CoreConfig& c, double T) {
  const double v = c.otg.limits.max_velocity_m_s;
  return v * (c.watchdog_cycles - 1) * T + braking(c, v, 0);
}

double across(const Vector3d& moved, const Vector3d& dir) {
  const Vector3d u = dir.normalized();
  return (moved - moved.dot(u) * u).norm();
}

// One SERVO from rest, 5 mm / 10 ms, 10 mm / 10 ms, 20 mm / 200 ms: each once
// ended in "a joint would exceed its speed limit" and a stop that moved the hand
// 21-77 mm, much of it in a direction never commanded. Now: no fault, the whole
// displacement along its direction, the speed limit kept, and past the target
// by no more than the documented bound (project mode: not at all).
TEST(CommandSemantics, OneLargeCommandFromRestMovesByWhatItAsks) {
  struct Case {
    Vector3d dp;
    double T;
  };
  for (const Case& k : {Case{{0.005, 0, 0}, 0.010}, Case{{0, 0.010, 0}, 0.010},
                        Case{{0.012, -0.012, 0.008}, 0.200}}) {
    for (auto mode : {OtgMode::paper, OtgMode::project}) {
      const CoreConfig c = shipped(mode);
      const Outcome o = script(mode, k.dp, k.T, 1, 1);
      SCOPED_TRACE(::testing::Message() << "mode " << static_cast<int>(mode) << " dp "
                                        << k.dp.transpose() * 1e3 << " mm, T " << k.T);
      EXPECT_FALSE(o.fault);
      EXPECT_EQ(o.end, State::holding);
      EXPECT_LE(o.peak_speed, c.otg.limits.max_velocity_m_s * 1.000001);
      const double along = o.moved.dot(k.dp.normalized());
      EXPECT_GE(along, k.dp.norm() * (1 - 1e-6));
      EXPECT_LT(across(o.moved, k.dp), 1e-6) << "straight: nothing across the command";
      if (mode == OtgMode::project) {
        EXPECT_NEAR(along, k.dp.norm(), 1e-6);
        EXPECT_LE(o.furthest, k.dp.norm() + 1e-6) << "a single command never passes its target";
      } else {
        EXPECT_LE(along - k.dp.norm(), paper_silence_bound(c, k.T));
      }
    }
  }
}

// 1 mm / 10 ms once moved the hand 4.92 mm in paper mode (the packet's speed kept
// for the watchdog's 3 T, then braking): that is the paper's design and stays
// within its documented bound; project mode rests on the 1 mm.
TEST(CommandSemantics, OneSmallCommandOvershootsOnlyAsDocumented) {
  const CoreConfig paper = shipped(OtgMode::paper);
  const Outcome p = script(OtgMode::paper, {0.001, 0, 0}, 0.010, 1, 1);
  EXPECT_FALSE(p.fault);
  EXPECT_GE(p.moved.x(), 0.001 * (1 - 1e-6));
  EXPECT_LE(p.moved.x() - 0.001, paper_silence_bound(paper, 0.010));
  EXPECT_LT(across(p.moved, {1, 0, 0}), 1e-6);
  const Outcome q = script(OtgMode::project, {0.001, 0, 0}, 0.010, 1, 1);
  EXPECT_NEAR(q.moved.x(), 0.001, 1e-6);
  std::printf(
      "one 1 mm / 10 ms command from rest: paper %.3f mm (bound %.3f mm), project %.3f mm\n",
      p.moved.x() * 1e3, (0.001 + paper_silence_bound(paper, 0.010)) * 1e3, q.moved.x() * 1e3);
}

// A stream of 50 x 1 mm at 10 ms once delivered 95.4 % of its sum (T declared
// 12 ms: 81.5 %; ended by HOLD: 91.7 %), and project mode overshot it by 3.8 %.
// Now the hand reaches the sum: project mode rests on it, paper mode passes it by
// no more than its documented bound; a HOLD brakes where the hand is.
TEST(CommandSemantics, StreamsAddUpToTheirSum) {
  for (auto mode : {OtgMode::paper, OtgMode::project}) {
    const CoreConfig c = shipped(mode);
    const double v_stream = 0.1;  // 1 mm per 10 ms
    for (double T : {0.010, 0.012}) {
      const Outcome o = script(mode, {0.001, 0, 0}, T, 50, 10);
      SCOPED_TRACE(::testing::Message() << "mode " << static_cast<int>(mode) << " T " << T);
      EXPECT_FALSE(o.fault);
      EXPECT_GE(o.moved.x(), 0.050 * 0.99);
      EXPECT_LT(across(o.moved, {1, 0, 0}), 1e-6);
      if (mode == OtgMode::project) {
        EXPECT_NEAR(o.moved.x(), 0.050, 1e-6);
      } else {
        EXPECT_LE(o.moved.x() - 0.050, paper_silence_bound(c, T));
      }
      std::printf("%s, 50 x 1 mm every 10 ms, T %.0f ms: moved %.3f mm (%.2f %% of the sum)\n",
                  mode == OtgMode::paper ? "paper" : "project", T * 1e3, o.moved.x() * 1e3,
                  o.moved.x() / 0.050 * 100);
    }
    const Outcome h = script(mode, {0.001, 0, 0}, 0.010, 50, 10, Mode::hold);
    EXPECT_FALSE(h.fault);
    EXPECT_EQ(h.end, State::holding);
    // The HOLD is taken 10 ms after the last SERVO: what that one had not
    // delivered by then, plus braking from the stream's speed.
    EXPECT_NEAR(h.moved.x(), 0.050, 0.001 + braking(c, v_stream, 0));
    std::printf("%s, the same stream ended by HOLD: moved %.3f mm\n",
                mode == OtgMode::paper ? "paper" : "project", h.moved.x() * 1e3);
  }
}

}  // namespace

namespace {

// Streaming +x at 200 mm/s until the arm stretches out: the joints' rates grow
// within a cycle faster than the generator's per-command planning follows. The
// tick brakes on the path once a joint passes 0.9 of its speed limit (and only
// where the IK then fails, in joint space, every joint coming to rest together):
// no joint past a limit, the hand near its line (docs/benchmarks.md).
TEST(CommandSemantics, StretchingOutBrakesOnThePath) {
  for (auto mode : {OtgMode::paper, OtgMode::project}) {
    const CoreConfig c = shipped(mode);
    vvs::test::CoreRig rig(c);
    rig.send(Mode::enable);
    const double dt = c.otg.period_s;
    Vector3d p_prev = rig.core.state().hand_position_m, line_p = p_prev, line_u = Vector3d::Zero();
    vvs::kin::Joints qd_prev = vvs::kin::Joints::Zero();
    bool stopping = false;
    double deviation = 0, travel = 0;
    for (int k = 0; k < 20'000; ++k) {
      const bool packet = !stopping && k % 10 == 0;
      const auto& s = packet ? rig.send(Mode::servo, Vector3d(0.002, 0, 0)) : rig.tick();
      ASSERT_TRUE(rig.core.model().within_limits(s.q_command));
      if (!stopping && s.fault != Fault::none) {
        stopping = true;
        line_p = p_prev;
        line_u = (s.hand_position_m - p_prev).normalized();
        SCOPED_TRACE(s.fault_detail);
        EXPECT_TRUE(s.fault == Fault::ik_failed || s.fault == Fault::joint_limit) << s.fault_detail;
      }
      for (int i = 0; i < vvs::kin::kJoints; ++i) {
        EXPECT_LE(
            std::abs(s.qd_command[i]),
            rig.core.model().limits[static_cast<std::size_t>(i)].max_velocity_rad_s * (1 + 1e-9));
        EXPECT_LE(
            std::abs(s.qd_command[i] - qd_prev[i]) / dt,
            std::max(c.max_joint_acceleration_rad_s2, c.joint_deceleration_rad_s2) * (1 + 1e-9));
      }
      if (stopping) {
        const Vector3d d = s.hand_position_m - line_p;
        deviation = std::max(deviation, (d - d.dot(line_u) * line_u).norm());
        travel = d.norm();
        if (s.state == State::fault && s.qd_command.isZero()) break;
      }
      qd_prev = s.qd_command;
      p_prev = s.hand_position_m;
    }
    ASSERT_TRUE(stopping) << "the arm never stretched out";
    EXPECT_EQ(rig.core.state().state, State::fault);
    EXPECT_LT(deviation, 0.5e-3);
    std::printf(
        "%s: stretched out: stopped %.3f mm on, largest deviation from the line %.4f mm (%s)\n",
        mode == OtgMode::paper ? "paper" : "project", travel * 1e3, deviation * 1e3,
        rig.core.state().fault_detail);
  }
}

}  // namespace
