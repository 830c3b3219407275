// ModbusDrives against the real sim-modbus-drives process, over Modbus TCP on
// loopback and Modbus RTU over a socat pseudo-terminal pair: configure checks,
// the enable sequence, CSP following, injected faults and their reset, link
// loss (SIGSTOP, SIGKILL + restart) and reconnection without re-enabling.
// Timeouts are failure guards, never timing assertions.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/units.hpp"
#include "hw/drives/cia402.hpp"
#include "support/modbus_rig.hpp"
#include "support/sim_modbus_process.hpp"

namespace {

namespace mb = vvs::modbus;
namespace cia402 = vvs::drives::cia402;
using cia402::State;
using vvs::drives::DriveFeedback;
using vvs::drives::DriveStatus;
using vvs::test::SimModbusProcess;

bool all_in(const std::array<State, 7>& s, std::initializer_list<State> allowed) {
  return std::all_of(s.begin(), s.end(), [&](State x) {
    return std::find(allowed.begin(), allowed.end(), x) != allowed.end();
  });
}

std::string states_text(const std::array<State, 7>& s) {
  std::string t;
  for (State x : s) t += std::string(cia402::state_name(x)) + "; ";
  return t;
}

struct Follow {
  int samples = 0;
  int not_ok = 0;
  double median_error = 0;       // measured against the target written the tick before
  std::array<double, 7> peak{};  // each joint's largest excursion along its path
  std::array<double, 7> back{};  // and the furthest it went the other way (overshoot)
  double max_speed = 0;
  double path_speed = 0;  // the path's peak speed
  bool settled = false;   // at the final target and at rest (within the guard time)
};

// Joint j follows q0_j ± A·sin²(πt/T) (alternating signs) for T, then holds q0
// until every joint is back and at rest (or a generous guard time passes).
// Nothing here depends on how promptly this machine runs the loop: the median
// error, the excursions and the settling are the same with an occasional stall.
Follow follow_path(mb::ModbusDrives& d, const vvs::kin::Joints& q0, double amplitude, double T,
                   double period_s) {
  Follow f;
  f.path_speed = amplitude * std::numbers::pi / T;
  vvs::kin::Joints target = q0;
  std::vector<double> errors;
  bool first = true;
  vvs::test::run_ticks(d, period_s, T, [&](double t, const DriveFeedback& fb) {
    if (fb.status != DriveStatus::ok) ++f.not_ok;
    if (!first) {
      errors.push_back((fb.position_rad - target).cwiseAbs().maxCoeff());
      f.max_speed = std::max(f.max_speed, fb.velocity_rad_s.cwiseAbs().maxCoeff());
    }
    for (int j = 0; j < 7; ++j) {
      const double along = (j % 2 ? -1 : 1) * (fb.position_rad[j] - q0[j]);
      f.peak[j] = std::max(f.peak[j], along);
      f.back[j] = std::max(f.back[j], -along);
    }
    first = false;
    const double s = std::sin(std::numbers::pi * std::min(t, T) / T);
    for (int j = 0; j < 7; ++j) target[j] = q0[j] + (j % 2 ? -1 : 1) * amplitude * s * s;
    (void)d.write(target);
    return true;
  });
  vvs::test::run_ticks(d, period_s, 10, [&](double, const DriveFeedback& fb) {
    if (fb.status != DriveStatus::ok) ++f.not_ok;
    (void)d.write(q0);
    f.settled = (fb.position_rad - q0).cwiseAbs().maxCoeff() < 1e-3 &&
                fb.velocity_rad_s.cwiseAbs().maxCoeff() < 1e-3;
    return !f.settled;
  });
  f.samples = static_cast<int>(errors.size());
  if (!errors.empty()) {
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    f.median_error = errors[errors.size() / 2];
  }
  return f;
}

void expect_followed(const Follow& f, double amplitude, const char* what) {
  std::string peaks;
  for (double p : f.peak) peaks += std::to_string(p) + " ";
  SCOPED_TRACE(std::string(what) + ": samples " + std::to_string(f.samples) + ", not ok " +
               std::to_string(f.not_ok) + ", median error " + std::to_string(f.median_error) +
               " rad, peaks " + peaks + "rad, max speed " + std::to_string(f.max_speed) +
               " rad/s, settled " + (f.settled ? "yes" : "no"));
  ASSERT_GT(f.samples, 20);
  EXPECT_EQ(f.not_ok, 0);
  // Close to the path: the paths peak at 0.21 rad/s, so 0.02 rad is about 0.1 s
  // of lag (about 10 ms when the machine is quiet), a margin for a busy machine.
  EXPECT_LT(f.median_error, 0.02);
  // Went where it was sent; and no runaway. (Not tighter: when this machine
  // stalls the I/O thread, the targets reach the drives as a jump, and the
  // simulated acceleration-limited position loop then overshoots by up to
  // v_max²/2a, 0.3 rad for the fast joints.)
  for (int j = 0; j < 7; ++j) {
    EXPECT_GT(f.peak[j], amplitude - 0.02) << "joint " << j + 1;
    EXPECT_LT(f.peak[j], amplitude + 0.5) << "joint " << j + 1;
    EXPECT_LT(f.back[j], 0.5) << "joint " << j + 1;
  }
  EXPECT_GT(f.max_speed, 0.5 * f.path_speed);  // the velocities show the motion
  EXPECT_TRUE(f.settled);                      // back on the final target, at rest
}

TEST(ModbusDrives, ConfigureNamesTheAxisThatDoesNotAnswer) {
  SimModbusProcess sim({"--axes", "6"});
  ASSERT_TRUE(sim.ready());
  mb::ModbusDrives d(vvs::test::tcp_config(sim.port()), vvs::test::default_scaling(),
                     vvs::test::cell_robot());
  try {
    d.configure();
    FAIL() << "configured against a 6-axis gateway";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("axis 7 (joint 7) does not answer"), std::string::npos) << m;
    EXPECT_NE(m.find("registers 18..20"), std::string::npos) << m;
    EXPECT_NE(m.find("Illegal data address"), std::string::npos) << m;  // libmodbus's text
  }
}

TEST(ModbusDrives, ConfigureWithoutGatewayNamesTheUri) {
  int port = 0;
  {
    SimModbusProcess sim;  // a port that was free a moment ago, and is again
    ASSERT_TRUE(sim.ready());
    port = sim.port();
  }
  mb::ModbusDrives d(vvs::test::tcp_config(port), vvs::test::default_scaling(),
                     vvs::test::cell_robot());
  try {
    d.configure();
    FAIL() << "configured without a gateway";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "ModbusDrives::configure: cannot connect to tcp://127.0.0.1:" +
                                         std::to_string(port) + ": Connection refused");
  }
  DriveFeedback fb;
  EXPECT_EQ(d.read(fb), DriveStatus::not_active);
  EXPECT_THROW(d.activate(), std::logic_error);
}

TEST(ModbusDrives, ConfigureChecksTheScalingAgainstTheJointLimits) {
  SimModbusProcess sim;
  ASSERT_TRUE(sim.ready());
  auto scaling = vvs::test::default_scaling();
  scaling[1].gear_ratio = 20000;  // ±120 deg at 2^20 counts per motor turn: beyond int32
  mb::ModbusDrives d(vvs::test::tcp_config(sim.port()), scaling, vvs::test::cell_robot());
  try {
    d.configure();
    FAIL() << "accepted a scaling that overflows the drive's position";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("joint 2"), std::string::npos) << m;
    EXPECT_NE(m.find("32-bit position range"), std::string::npos) << m;
  }
}

TEST(ModbusDrives, ConstructorRefusesAConfigTheBudgetRefuses) {
  mb::ModbusConfig c;
  c.uri = "rtu:/dev/ttyUSB0";
  c.cycle_s = 0.001;
  EXPECT_THROW(mb::ModbusDrives(c, vvs::test::default_scaling(), vvs::test::cell_robot()),
               std::invalid_argument);
}

TEST(ModbusDrives, EnablesSevenAxesFollowsAPathAndPowersDown) {
  // Low word first and an address offset on both sides; negative start angles.
  SimModbusProcess sim({"--word-order", "low_first", "--address-offset", "1000", "--start-deg",
                        "10,-20,30,-40,50,-60,70", "--watchdog-ms", "1000"});
  ASSERT_TRUE(sim.ready());
  auto cfg = vvs::test::tcp_config(sim.port());
  cfg.word_order = mb::WordOrder::low_first;
  cfg.address_offset = 1000;
  mb::ModbusDrives d(cfg, vvs::test::default_scaling(), vvs::test::cell_robot());
  d.configure();

  DriveFeedback fb;
  EXPECT_EQ(d.read(fb), DriveStatus::not_active);
  const double start[] = {10, -20, 30, -40, 50, -60, 70};
  for (int j = 0; j < 7; ++j)
    EXPECT_NEAR(fb.position_rad[j], start[j] * vvs::kRadPerDeg, 1e-6) << j;
  EXPECT_EQ(d.write(fb.position_rad), DriveStatus::not_active);  // nothing is sent
  EXPECT_TRUE(all_in(d.axis_states(), {State::switch_on_disabled})) << states_text(d.axis_states());

  d.activate();
  EXPECT_EQ(d.read(fb), DriveStatus::ok);
  EXPECT_TRUE(all_in(d.axis_states(), {State::operation_enabled})) << states_text(d.axis_states());
  for (int j = 0; j < 7; ++j)
    EXPECT_NEAR(fb.position_rad[j], start[j] * vvs::kRadPerDeg, 1e-6) << j;
  EXPECT_EQ(d.fault_text(), "");

  expect_followed(follow_path(d, fb.position_rad, 0.2, 3.0, 0.002), 0.2, "TCP, 2 ms");

  d.deactivate();
  EXPECT_EQ(d.read(fb), DriveStatus::not_active);
  EXPECT_TRUE(all_in(d.axis_states(), {State::ready_to_switch_on})) << states_text(d.axis_states());
  EXPECT_EQ(d.write(fb.position_rad), DriveStatus::not_active);
  // Powered down where it stopped: the path ended where it began.
  for (int j = 0; j < 7; ++j)
    EXPECT_NEAR(fb.position_rad[j], start[j] * vvs::kRadPerDeg, 1e-3) << j;
  EXPECT_GT(d.counters().cycles, 100u);
}

TEST(ModbusDrives, InjectedFaultIsReportedWithItsCodeAndResetByActivate) {
  SimModbusProcess sim({"--fault-axis", "3", "--fault-code", "0x7305", "--fault-after-ms", "300",
                        "--watchdog-ms", "1000"});
  ASSERT_TRUE(sim.ready());
  mb::ModbusDrives d(vvs::test::tcp_config(sim.port()), vvs::test::default_scaling(),
                     vvs::test::cell_robot());
  const vvs::kin::Joints hold = vvs::test::enable_and_hold(d);
  DriveFeedback fb;
  bool faulted = false;
  vvs::test::run_ticks(d, 0.002, 10, [&](double, const DriveFeedback& f) {
    faulted = f.status == DriveStatus::fault;
    if (!faulted) (void)d.write(hold);
    return !faulted;
  });
  ASSERT_TRUE(faulted) << "no fault reported";
  EXPECT_TRUE(sim.child().wait_for("axis 3: fault 0x7305", 5));
  // Wait for the fault reaction to end in the fault state.
  vvs::test::run_ticks(d, 0.002, 5, [&](double, const DriveFeedback&) {
    return d.axis_states()[2] != State::fault;
  });
  EXPECT_EQ(d.axis_states()[2], State::fault);
  const std::string text = d.fault_text();
  EXPECT_NE(text.find("axis 3 (joint 3): fault 0x7305 position encoder error"), std::string::npos)
      << text;
  EXPECT_EQ(d.write(hold), DriveStatus::fault);
  // The other axes stay enabled, holding.
  for (int a : {0, 1, 3, 4, 5, 6}) EXPECT_EQ(d.axis_states()[a], State::operation_enabled) << a;

  d.activate();  // fault reset (rising edge of bit 7), then the power state machine
  EXPECT_EQ(d.read(fb), DriveStatus::ok);
  EXPECT_TRUE(all_in(d.axis_states(), {State::operation_enabled})) << states_text(d.axis_states());
  EXPECT_EQ(d.fault_text(), "");
  int not_ok = 0;
  vvs::test::run_ticks(d, 0.002, 0.5, [&](double, const DriveFeedback& f) {
    not_ok += f.status != DriveStatus::ok;
    (void)d.write(f.position_rad);
    return true;
  });
  EXPECT_EQ(not_ok, 0);  // the fault was injected once
}

TEST(ModbusDrives, StoppedGatewayIsBusLostAndTheLinkComesBackDisabled) {
  SimModbusProcess sim({"--watchdog-ms", "300"});
  ASSERT_TRUE(sim.ready());
  mb::ModbusDrives d(vvs::test::tcp_config(sim.port()), vvs::test::default_scaling(),
                     vvs::test::cell_robot());
  const vvs::kin::Joints hold = vvs::test::enable_and_hold(d);
  DriveFeedback fb;

  sim.signal(SIGSTOP);
  bool lost = false;
  vvs::test::run_ticks(d, 0.002, 10, [&](double, const DriveFeedback& f) {
    lost = f.status == DriveStatus::bus_lost;
    if (!lost) (void)d.write(hold);
    return !lost;
  });
  ASSERT_TRUE(lost);
  EXPECT_EQ(d.write(hold), DriveStatus::bus_lost);
  const std::string text = d.fault_text();
  EXPECT_NE(text.find("Modbus link to tcp://127.0.0.1:" + std::to_string(sim.port()) + " lost"),
            std::string::npos)
      << text;
  EXPECT_THROW(d.activate(), std::runtime_error);  // not while the link is down
  // Stopped for longer than the gateway's watchdog (bus_lost took link_lost_ms already).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  sim.signal(SIGCONT);

  // The link comes back, the axes do not: the gateway stopped them, the master
  // does not enable them on its own.
  ASSERT_TRUE(vvs::test::wait_status(d, DriveStatus::not_active, 10)) << d.fault_text();
  EXPECT_TRUE(
      sim.child().wait_for("watchdog: no command for 300 ms: quick stop of axes 1 2 3 4 5 6 7", 5));
  vvs::test::run_ticks(d, 0.002, 1.0, [&](double, const DriveFeedback& f) {
    EXPECT_EQ(f.status, DriveStatus::not_active);
    EXPECT_EQ(d.write(hold), DriveStatus::not_active);
    return true;
  });
  EXPECT_TRUE(all_in(d.axis_states(), {State::switch_on_disabled})) << states_text(d.axis_states());
  EXPECT_NE(d.fault_text().find("was lost"), std::string::npos) << d.fault_text();
  EXPECT_GE(d.counters().reconnects, 1u);

  d.activate();
  EXPECT_EQ(d.read(fb), DriveStatus::ok);
  EXPECT_EQ(d.fault_text(), "");
}

// A gateway that refuses every request, or answers each later than the
// master's response timeout (100 ms here): the master reports bus_lost with the
// reason, nothing moves (the gateway's watchdog stops the axes), and once the
// gateway behaves again the link is back with the axes disabled.
TEST(ModbusDrives, AGatewayThatRefusesOrAnswersLateIsBusLostWithItsReasonAndNothingMoves) {
  struct Case {
    std::vector<std::string> args;
    std::string reason;
  };
  const std::vector<Case> cases = {
      {{"--refuse-with", "4"},
       "the gateway refused every transaction for more than 1000 ms (exception 4: "},
      {{"--answer-delay-ms", "250"}, "no answer for more than 1000 ms (last error: "},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args[0]);
    std::vector<std::string> args = {"--watchdog-ms", "100", "--misbehave-on-sigusr2"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    SimModbusProcess sim(args);
    ASSERT_TRUE(sim.ready());
    mb::ModbusDrives d(vvs::test::tcp_config(sim.port()), vvs::test::default_scaling(),
                       vvs::test::cell_robot());
    const vvs::kin::Joints hold = vvs::test::enable_and_hold(d);
    sim.signal(SIGUSR2);
    ASSERT_TRUE(sim.child().wait_for("misbehaving:", 5));
    bool lost = false;
    vvs::test::run_ticks(d, 0.002, 10, [&](double, const DriveFeedback& f) {
      lost = f.status == DriveStatus::bus_lost;
      if (!lost) (void)d.write(hold);
      return !lost;
    });
    ASSERT_TRUE(lost);
    EXPECT_NE(d.fault_text().find(c.reason), std::string::npos) << d.fault_text();
    EXPECT_TRUE(sim.child().wait_for("watchdog: no command for 100 ms: quick stop", 5));
    sim.signal(SIGUSR2);
    ASSERT_TRUE(sim.child().wait_for("behaving again", 5));
    ASSERT_TRUE(vvs::test::wait_status(d, DriveStatus::not_active, 10)) << d.fault_text();
    DriveFeedback fb;
    (void)d.read(fb);
    EXPECT_LT((fb.position_rad - hold).cwiseAbs().maxCoeff(), 1e-3);  // it never moved
    EXPECT_TRUE(all_in(d.axis_states(), {State::switch_on_disabled, State::quick_stop_active}))
        << states_text(d.axis_states());
  }
}

TEST(ModbusDrives, GatewayRestartedOnTheSamePortIsReconnectedNotEnabled) {
  auto sim = std::make_unique<SimModbusProcess>(std::vector<std::string>{"--watchdog-ms", "1000"});
  ASSERT_TRUE(sim->ready());
  const int port = sim->port();
  mb::ModbusDrives d(vvs::test::tcp_config(port), vvs::test::default_scaling(),
                     vvs::test::cell_robot());
  const vvs::kin::Joints start = vvs::test::enable_and_hold(d);
  DriveFeedback fb;
  expect_followed(follow_path(d, start, 0.1, 1.5, 0.002), 0.1, "before the restart");

  sim->stop(SIGKILL);  // the gateway is gone: power cut, cable pulled
  ASSERT_TRUE(vvs::test::wait_status(d, DriveStatus::bus_lost, 10));
  EXPECT_EQ(d.write(start), DriveStatus::bus_lost);

  sim = std::make_unique<SimModbusProcess>(
      std::vector<std::string>{"--port", std::to_string(port), "--watchdog-ms", "1000"});
  ASSERT_TRUE(sim->ready());
  ASSERT_TRUE(vvs::test::wait_status(d, DriveStatus::not_active, 10)) << d.fault_text();
  EXPECT_TRUE(sim->child().wait_for("client connected", 5));
  vvs::test::run_ticks(d, 0.002, 0.5, [&](double, const DriveFeedback& f) {
    EXPECT_EQ(f.status, DriveStatus::not_active);
    return true;
  });
  EXPECT_TRUE(all_in(d.axis_states(), {State::switch_on_disabled})) << states_text(d.axis_states());
  EXPECT_GE(d.counters().reconnects, 1u);

  d.activate();
  (void)d.read(fb);
  EXPECT_EQ(fb.status, DriveStatus::ok);
  expect_followed(follow_path(d, fb.position_rad, 0.1, 1.5, 0.002), 0.1, "after the restart");
}

#define SKIP_WITHOUT_SOCAT()                                                      \
  if (!vvs::test::SocatPtys::available())                                         \
  GTEST_SKIP() << "socat is not installed (apt-get install socat; "               \
                  "bringup/packages-controller.txt lists it): Modbus RTU over a " \
                  "pseudo-terminal pair not tested"

// 921600 baud 8E1, 7 axes: 4.9 ms busy per FC23; a 10 ms cycle is 49 % load.
mb::ModbusConfig rtu_config(const std::string& device) {
  mb::ModbusConfig cfg;
  cfg.uri = "rtu:" + device;
  cfg.baud = 921600;
  cfg.slave_id = 5;
  cfg.cycle_s = 0.010;
  // Failure guards sized for a busy machine: an answer crosses socat and two
  // pseudo-terminals (five processes and kernel workers to schedule).
  cfg.response_timeout_s = 1.0;
  cfg.byte_timeout_s = 0.1;
  cfg.link_lost_s = 3.0;
  cfg.activate_timeout_s = 5;
  return cfg;
}

TEST(ModbusDrives, FollowsOverRtuOnAPseudoTerminalPair) {
  SKIP_WITHOUT_SOCAT();
  vvs::test::SocatPtys pty;
  ASSERT_TRUE(pty.ready()) << "socat gave no pseudo-terminal pair";
  SimModbusProcess sim(
      {"--rtu", pty.a(), "--baud", "921600", "--slave-id", "5", "--watchdog-ms", "3000"});
  ASSERT_TRUE(sim.ready());
  const mb::ModbusConfig cfg = rtu_config(pty.b());
  EXPECT_EQ(mb::find_problem(cfg, 7).key, "") << mb::find_problem(cfg, 7).what;
  mb::ModbusDrives d(cfg, vvs::test::default_scaling(), vvs::test::cell_robot());
  d.configure();
  d.activate();
  DriveFeedback fb;
  EXPECT_EQ(d.read(fb), DriveStatus::ok);
  EXPECT_TRUE(all_in(d.axis_states(), {State::operation_enabled})) << states_text(d.axis_states());
  expect_followed(follow_path(d, fb.position_rad, 0.2, 3.0, 0.010), 0.2, "RTU, 10 ms");
  d.deactivate();
  EXPECT_TRUE(all_in(d.axis_states(), {State::ready_to_switch_on})) << states_text(d.axis_states());
}

TEST(ModbusDrives, RtuLinkLossIsBusLostAndTheLinkComesBackDisabled) {
  SKIP_WITHOUT_SOCAT();
  vvs::test::SocatPtys pty;
  ASSERT_TRUE(pty.ready()) << "socat gave no pseudo-terminal pair";
  SimModbusProcess sim(
      {"--rtu", pty.a(), "--baud", "921600", "--slave-id", "5", "--watchdog-ms", "300"});
  ASSERT_TRUE(sim.ready());
  mb::ModbusDrives d(rtu_config(pty.b()), vvs::test::default_scaling(), vvs::test::cell_robot());
  d.configure();
  d.activate();
  sim.signal(SIGSTOP);
  ASSERT_TRUE(vvs::test::wait_status(d, DriveStatus::bus_lost, 10));
  EXPECT_NE(d.fault_text().find("Modbus link to rtu:" + pty.b() + " lost"), std::string::npos)
      << d.fault_text();
  sim.signal(SIGCONT);
  // The serial line is asked every cycle; once the gateway answers, the axes
  // are down (its watchdog) and stay down until activate().
  ASSERT_TRUE(vvs::test::wait_status(d, DriveStatus::not_active, 10)) << d.fault_text();
  EXPECT_TRUE(sim.child().wait_for("watchdog: no command for 300 ms", 5));
  vvs::test::run_ticks(d, 0.01, 0.5, [&](double, const DriveFeedback& f) {
    EXPECT_EQ(f.status, DriveStatus::not_active);
    return true;
  });
  EXPECT_TRUE(all_in(d.axis_states(), {State::switch_on_disabled})) << states_text(d.axis_states());
  d.activate();
  DriveFeedback fb;
  EXPECT_EQ(d.read(fb), DriveStatus::ok);
}

TEST(ModbusDrives, ActivateNamesTheAxisStuckInFault) {
  // Axis 3 faults 100 ms after enabling, and a reset does not clear it.
  SimModbusProcess sim({"--fault-axis", "3", "--fault-code", "0x7305", "--fault-after-ms", "100",
                        "--fault-persistent", "--watchdog-ms", "1000"});
  ASSERT_TRUE(sim.ready());
  auto cfg = vvs::test::tcp_config(sim.port());
  cfg.activate_timeout_s = 1.0;
  mb::ModbusDrives d(cfg, vvs::test::default_scaling(), vvs::test::cell_robot());
  d.configure();
  d.activate();
  ASSERT_TRUE(vvs::test::wait_status(d, DriveStatus::fault, 10));
  try {
    d.activate();
    FAIL() << "activated with an axis that cannot be reset";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("not every axis reached operation enabled within 1000 ms: axis 3 (joint 3) "
                     "is stuck in 'fault"),
              std::string::npos)
        << m;
    EXPECT_NE(m.find("0x7305 position encoder error"), std::string::npos) << m;
  }
  // Nothing is left half-enabled: the master quick-stops every axis.
  vvs::test::run_ticks(d, 0.002, 5, [&](double, const DriveFeedback&) {
    return !all_in(d.axis_states(),
                   {State::switch_on_disabled, State::fault, State::fault_reaction_active});
  });
  EXPECT_TRUE(all_in(d.axis_states(),
                     {State::switch_on_disabled, State::fault, State::fault_reaction_active}))
      << states_text(d.axis_states());
}

}  // namespace
