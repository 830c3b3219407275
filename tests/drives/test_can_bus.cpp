// The CanBus backends: SimBus in process, SocketcandBus against the real
// fakecan-hub process.
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "drives/hub_process.hpp"
#include "hw/can/sim_bus.hpp"
#include "hw/can/socketcand_bus.hpp"

namespace {

using namespace vvs::can;

CanFrame frame(std::uint32_t id, std::uint8_t b) {
  CanFrame f;
  f.id = id;
  f.length = 1;
  f.data[0] = b;
  return f;
}

TEST(SimBus, DeliversToEveryOtherNodeInOrder) {
  SimBus bus;
  auto& a = bus.add_node();
  auto& b = bus.add_node();
  auto& c = bus.add_node();
  bus.set_time_ns(42);
  EXPECT_EQ(a.send(frame(0x80, 1)), SendStatus::ok);
  EXPECT_EQ(a.send(frame(0x81, 2)), SendStatus::ok);
  CanFrame f;
  for (auto* n : {&b, &c}) {
    ASSERT_TRUE(n->receive(f));
    EXPECT_EQ(f.id, 0x80u);
    EXPECT_EQ(f.timestamp_ns, 42);
    ASSERT_TRUE(n->receive(f));
    EXPECT_EQ(f.id, 0x81u);
    EXPECT_FALSE(n->receive(f));
  }
  EXPECT_FALSE(a.receive(f));
}

TEST(SimBus, FaultsAreStatuses) {
  SimBus bus;
  auto& a = bus.add_node();
  auto& b = bus.add_node();
  bus.drop_every(4);
  for (int i = 0; i < 8; ++i) a.send(frame(0x100, static_cast<std::uint8_t>(i)));
  EXPECT_EQ(bus.dropped(), 2u);
  EXPECT_EQ(bus.delivered(), 6u);
  bus.set_state(BusState::bus_off);
  EXPECT_EQ(a.send(frame(0x100, 0)), SendStatus::bus_off);
  EXPECT_EQ(b.state(), BusState::bus_off);
  CanFrame too_long = frame(0x1, 0);
  too_long.length = 9;
  bus.set_state(BusState::active);
  EXPECT_EQ(a.send(too_long), SendStatus::invalid);
}

bool receive_within(CanBus& bus, CanFrame& f, int ms) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  while (std::chrono::steady_clock::now() < end) {
    if (bus.receive(f)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

TEST(SocketcandBus, TalksThroughFakecanHub) {
  vvs::test::HubProcess hub;
  SocketcandBus a("127.0.0.1", hub.port(), "can0"), b("127.0.0.1", hub.port(), "can0");
  a.open();
  b.open();
  EXPECT_EQ(a.state(), BusState::active);
  EXPECT_EQ(a.send(frame(0x601, 0x40)), SendStatus::ok);
  CanFrame f;
  ASSERT_TRUE(receive_within(b, f, 2000));
  EXPECT_EQ(f.id, 0x601u);
  EXPECT_EQ(f.data[0], 0x40);
  EXPECT_FALSE(b.receive(f));  // non-blocking: nothing more
  // The hub goes away: the bus says so instead of blocking or crashing.
  hub.stop();
  bool lost = false;
  for (int i = 0; i < 200 && !lost; ++i) {
    a.send(frame(0x601, 0));
    b.receive(f);
    lost = a.state() == BusState::disconnected && b.state() == BusState::disconnected;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(lost);
  EXPECT_EQ(a.send(frame(0x601, 0)), SendStatus::disconnected);
}

TEST(SocketcandBus, OpenFailsWithTheReason) {
  vvs::test::HubProcess hub;
  SocketcandBus wrong("127.0.0.1", hub.port(), "can7");
  try {
    wrong.open();
    FAIL() << "opened a bus the hub does not serve";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open bus: < error no such bus can7 >"),
              std::string::npos)
        << e.what();
  }
  hub.stop();
  SocketcandBus none("127.0.0.1", hub.port(), "can0");
  EXPECT_THROW(none.open(), std::runtime_error);
}

}  // namespace
