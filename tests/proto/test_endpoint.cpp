// Two real endpoints on loopback UDP sockets.
#include <atomic>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "proto/secure_endpoint.hpp"
#include "support/link_fixtures.hpp"

namespace {

using vvs::proto::EndpointOptions;
using vvs::proto::PeerRole;
using vvs::proto::SecureEndpoint;
using vvs::proto::UdpAddress;
using vvs::proto::UdpSocket;
using vvs::proto::Verdict;

struct Loopback : ::testing::Test {
  vvs::proto::SharedKey key = vvs::test::key_of(5);
  SecureEndpoint controller{
      key, {UdpAddress::resolve("127.0.0.1", 0), PeerRole::controller, PeerRole::host, 1400}};
  SecureEndpoint host{
      key, {UdpAddress::resolve("127.0.0.1", 0), PeerRole::host, PeerRole::controller, 1400}};
  SecureEndpoint::Received in;
};

TEST_F(Loopback, CommandAndTelemetryFlowBothWays) {
  auto cmd = vvs::test::full_command(11);
  ASSERT_TRUE(host.send(cmd, controller.local_address()));
  ASSERT_TRUE(controller.receive(2000, in));
  ASSERT_TRUE(in.envelope.has_command());
  EXPECT_EQ(in.envelope.command().sequence(), 11u);
  EXPECT_EQ(in.from.port(), host.local_address().port());

  auto tel = vvs::test::full_telemetry();
  ASSERT_TRUE(controller.send(tel, host.local_address()));
  ASSERT_TRUE(host.receive(2000, in));
  EXPECT_TRUE(in.envelope.has_telemetry());
}

TEST_F(Loopback, TimeOutWithNothingToRead) {
  EXPECT_FALSE(controller.receive(20, in));
}

TEST_F(Loopback, HostileDatagramsAreCountedAndSkipped) {
  UdpSocket raw(UdpAddress::resolve("127.0.0.1", 0));
  const auto to = controller.local_address();
  raw.send_to({}, to);                                    // empty: truncated
  raw.send_to(std::vector<std::uint8_t>(5000, 'V'), to);  // oversized
  raw.send_to(std::vector<std::uint8_t>(100, 0), to);     // bad magic
  // A genuine datagram after the junk still gets through.
  auto cmd = vvs::test::full_command(1);
  ASSERT_TRUE(host.send(cmd, to));
  ASSERT_TRUE(controller.receive(2000, in));
  EXPECT_EQ(in.envelope.command().sequence(), 1u);
  const auto& rx = controller.receiver();
  EXPECT_EQ(rx.count(Verdict::truncated), 1u);
  EXPECT_EQ(rx.count(Verdict::oversized), 1u);
  EXPECT_EQ(rx.count(Verdict::bad_magic), 1u);
  EXPECT_EQ(rx.count(Verdict::ok), 1u);
}

TEST_F(Loopback, ReplayedDatagramOnTheWireIsRefused) {
  // Capture what the host sends with a plain socket, then replay it.
  UdpSocket sniffer(UdpAddress::resolve("127.0.0.1", 0));
  auto cmd = vvs::test::full_command(1);
  ASSERT_TRUE(host.send(cmd, sniffer.local_address()));
  std::vector<std::uint8_t> captured(2000);
  const auto n = sniffer.receive(captured, 2000, nullptr);
  ASSERT_TRUE(n.has_value());
  captured.resize(*n);
  sniffer.send_to(captured, controller.local_address());
  sniffer.send_to(captured, controller.local_address());
  ASSERT_TRUE(controller.receive(2000, in));
  EXPECT_FALSE(controller.receive(200, in));
  EXPECT_EQ(controller.receiver().count(Verdict::ok), 1u);
  EXPECT_EQ(controller.receiver().count(Verdict::replayed), 1u);
}

TEST_F(Loopback, AFloodOfJunkDoesNotHoldUpTheCaller) {
  std::atomic<bool> stop{false};
  const auto to = controller.local_address();
  std::thread flood([&] {
    UdpSocket raw(UdpAddress::resolve("127.0.0.1", 0));
    const std::vector<std::uint8_t> junk(200, 'V');
    while (!stop.load()) raw.send_to(junk, to);
  });
  // receive() returns (false: nothing authentic) although datagrams keep coming.
  EXPECT_FALSE(controller.receive(100, in));
  stop = true;
  flood.join();
  EXPECT_GT(controller.receiver().count(Verdict::bad_version), 0u);  // all bytes "V"
}

TEST(UdpAddress, ResolvesAndRefuses) {
  EXPECT_EQ(UdpAddress::resolve("127.0.0.1", 47001).to_string(), "127.0.0.1:47001");
  EXPECT_EQ(UdpAddress::resolve("::1", 5).to_string(), "[::1]:5");
  EXPECT_THROW(UdpAddress::resolve("no such host.invalid", 1), vvs::proto::NetworkError);
}

TEST(UdpSocket, BindingATakenPortFails) {
  UdpSocket a(UdpAddress::resolve("127.0.0.1", 0));
  EXPECT_THROW(UdpSocket b(a.local_address()), vvs::proto::NetworkError);
}

}  // namespace
