// The vision server's link to the controller against a real endpoint playing
// the controller on loopback UDP.
#include <gtest/gtest.h>

#include "host/server/controller_link.hpp"
#include "proto/secure_endpoint.hpp"
#include "support/link_fixtures.hpp"

namespace {

using vvs::proto::PeerRole;
using vvs::proto::SecureEndpoint;
using vvs::proto::UdpAddress;
using vvs::server::ControllerLink;
using vvs::server::ControllerStatus;

struct LinkToController : ::testing::Test {
  vvs::proto::SharedKey key = vvs::test::key_of(9);
  SecureEndpoint controller{
      key, {UdpAddress::resolve("127.0.0.1", 0), PeerRole::controller, PeerRole::host, 1400}};
  vvs::proto::Link link{key, UdpAddress::resolve("127.0.0.1", 0), controller.local_address(), 1400};
  SecureEndpoint::Received in;

  // The host's address, from a command it sends.
  UdpAddress host_address(ControllerLink& ctl) {
    ctl.send(vvs::test::full_command(1));
    EXPECT_TRUE(controller.receive(2000, in));
    return in.from;
  }
  vvs::v1::Envelope telemetry(std::uint64_t sequence) {
    auto t = vvs::test::full_telemetry();
    t.mutable_telemetry()->set_sequence(sequence);
    t.mutable_telemetry()->clear_faults();
    t.mutable_telemetry()->set_state(vvs::v1::SUPERVISOR_STATE_HOLDING);
    return t;
  }
};

TEST_F(LinkToController, TelemetryThatStopsIsAFaultNamingTheSilence) {
  ControllerLink ctl(link, {}, 0.1);
  const UdpAddress host = host_address(ctl);
  for (std::uint64_t s = 1; s <= 3; ++s) {
    auto t = telemetry(s);
    ASSERT_TRUE(controller.send(t, host));
  }
  ASSERT_TRUE(ctl.wait([](const ControllerStatus& st) { return st.telemetry == 3; }, 2.0));
  // The controller dies: nothing more comes.
  ASSERT_TRUE(ctl.wait([](const ControllerStatus& st) { return st.faulted; }, 5.0));
  const ControllerStatus st = ctl.status();
  EXPECT_NE(st.fault.find("the controller went silent: no telemetry for"), std::string::npos)
      << st.fault;
  EXPECT_EQ(st.latest.sequence(), 3u);
}

TEST_F(LinkToController, NoSilenceFaultBeforeTheFirstTelemetry) {
  // A controller that has not answered yet is the ENABLE wait's business (it
  // times out with its own message), not a silence.
  ControllerLink ctl(link, {}, 0.02);
  host_address(ctl);
  EXPECT_FALSE(ctl.wait([](const ControllerStatus& st) { return st.faulted; }, 0.3));
  EXPECT_FALSE(ctl.status().seen);
}

TEST_F(LinkToController, AFaultReportedByTheControllerKeepsItsReason) {
  ControllerLink ctl(link, {}, 0.1);
  const UdpAddress host = host_address(ctl);
  auto t = telemetry(1);
  auto& f = *t.mutable_telemetry()->add_faults();
  f.set_reason("joint 5: EMCY 0x7305");
  ASSERT_TRUE(controller.send(t, host));
  ASSERT_TRUE(ctl.wait([](const ControllerStatus& st) { return st.faulted; }, 2.0));
  // The silence that follows does not overwrite the first reason.
  ASSERT_FALSE(
      ctl.wait([](const ControllerStatus& st) { return st.fault != "joint 5: EMCY 0x7305"; }, 0.4));
}

}  // namespace
