// SocketCanBus: the frame conversion and the open() errors run everywhere; the
// bus itself needs a kernel with AF_CAN and a vcan0 that is up, e.g.
//   sudo modprobe vcan && sudo ip link add vcan0 type vcan && sudo ip link set vcan0 up
// and skips, saying so, on a kernel without AF_CAN.
#include <cerrno>
#include <chrono>
#include <cstring>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <linux/can.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include "hw/can/socketcan_bus.hpp"
#include "hw/can/socketcan_frame.hpp"
#include "support/can_wait.hpp"

namespace {

using namespace vvs::can;

constexpr const char* kSkip = "kernel has no AF_CAN / no vcan0: SocketCAN test skipped";

// The MTU of vcan0 if this kernel can run the bus tests, else 0.
int vcan0_mtu() {
  const int s = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) return 0;
  ifreq ifr{};
  std::strcpy(ifr.ifr_name, "vcan0");
  int mtu = 0;
  if (::ioctl(s, SIOCGIFMTU, &ifr) == 0 && ::ioctl(s, SIOCGIFFLAGS, &ifr) == 0 &&
      (ifr.ifr_flags & IFF_UP)) {
    ::ioctl(s, SIOCGIFMTU, &ifr);
    mtu = ifr.ifr_mtu;
  }
  ::close(s);
  return mtu;
}

#define SKIP_WITHOUT_VCAN0() \
  if (vcan0_mtu() == 0) GTEST_SKIP() << kSkip

using vvs::test::receive_within;

CanFrame frame(std::uint32_t id, std::uint8_t len, bool extended = false) {
  CanFrame f;
  f.id = id;
  f.extended = extended;
  f.length = len;
  for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  return f;
}

TEST(SocketCanFrame, ConvertsEveryKindBothWays) {
  canfd_frame k;
  CanFrame back;
  // Extended data frame.
  auto f = frame(0x1ABCDEF, 3, true);
  ASSERT_EQ(to_kernel(f, k), CAN_MTU);
  EXPECT_EQ(k.can_id, 0x1ABCDEFu | CAN_EFF_FLAG);
  EXPECT_EQ(k.len, 3);
  EXPECT_EQ(k.data[2], 0xA2);
  ASSERT_TRUE(from_kernel(k, CAN_MTU, back));
  EXPECT_TRUE(back.extended);
  EXPECT_EQ(back.id, 0x1ABCDEFu);
  EXPECT_EQ(back.data[2], 0xA2);
  // Standard RTR.
  f = frame(0x701, 0);
  f.remote = true;
  f.length = 1;
  ASSERT_EQ(to_kernel(f, k), CAN_MTU);
  EXPECT_EQ(k.can_id, 0x701u | CAN_RTR_FLAG);
  ASSERT_TRUE(from_kernel(k, CAN_MTU, back));
  EXPECT_TRUE(back.remote);
  EXPECT_FALSE(back.extended);
  EXPECT_EQ(back.length, 1);
  // CAN FD with bit rate switch.
  f = frame(0x123, 48);
  f.fd = true;
  f.fd_flags = kCanFdBrs;
  ASSERT_EQ(to_kernel(f, k), CANFD_MTU);
  EXPECT_EQ(k.flags, CANFD_BRS);
  ASSERT_TRUE(from_kernel(k, CANFD_MTU, back));
  EXPECT_TRUE(back.fd);
  EXPECT_EQ(back.length, 48);
  EXPECT_EQ(back.data[47], static_cast<std::uint8_t>(0xA0 + 47));
  // An error frame from the kernel: class in the id, details in the data.
  std::memset(&k, 0, sizeof k);
  k.can_id = CAN_ERR_FLAG | kCanErrCrtl;
  k.len = 8;
  k.data[1] = kCanErrCrtlRxPassive;
  ASSERT_TRUE(from_kernel(k, CAN_MTU, back));
  EXPECT_TRUE(back.error);
  EXPECT_EQ(back.id, kCanErrCrtl);
  EXPECT_EQ(next_bus_state(BusState::active, back), BusState::error_passive);
  // Not a CAN frame size; not sendable.
  EXPECT_FALSE(from_kernel(k, 10, back));
  f = frame(0x800, 0);
  EXPECT_EQ(to_kernel(f, k), 0u);
  f = frame(0x100, 9);
  EXPECT_EQ(to_kernel(f, k), 0u);
}

TEST(SocketCanBus, OpenFailsNamingTheInterfaceAndTheReason) {
  SocketCanBus bus("vvsnocan7");
  try {
    bus.open();
    FAIL() << "opened an interface that does not exist";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("vvsnocan7"), std::string::npos) << what;
    const int s = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (s < 0) {
      EXPECT_NE(what.find("the kernel lacks CAN support"), std::string::npos) << what;
      EXPECT_NE(what.find(std::strerror(EAFNOSUPPORT)), std::string::npos) << what;
    } else {
      ::close(s);
      EXPECT_NE(what.find(std::strerror(ENODEV)), std::string::npos) << what;
    }
  }
  EXPECT_EQ(bus.state(), BusState::disconnected);
  EXPECT_EQ(bus.send(frame(0x100, 1)), SendStatus::disconnected);
  CanFrame f;
  EXPECT_FALSE(bus.receive(f));
}

TEST(SocketCanBus, RefusesNamesNoInterfaceCanHave) {
  EXPECT_THROW(SocketCanBus(""), std::invalid_argument);
  EXPECT_THROW(SocketCanBus("a-name-of-16-chr"), std::invalid_argument);
  EXPECT_THROW(SocketCanBus("can/0"), std::invalid_argument);
  EXPECT_THROW(SocketCanBus("vcan0", {.fd = false, .filters = {{0x800, 0x7FF, false}}}),
               std::invalid_argument);
  EXPECT_EQ(SocketCanBus("can0").name(), "socketcan:can0");
  EXPECT_EQ(SocketCanBus("can0", {.fd = true, .filters = {}}).name(), "socketcan-fd:can0");
}

TEST(SocketCanBus, SendsAndReceivesOnVcan0) {
  SKIP_WITHOUT_VCAN0();
  SocketCanBus a("vcan0"), b("vcan0");
  a.open();
  b.open();
  EXPECT_EQ(a.state(), BusState::active);
  const auto before = std::chrono::system_clock::now();
  ASSERT_EQ(a.send(frame(0x181, 3)), SendStatus::ok);
  auto ext = frame(0x18FF0001, 8, true);
  ASSERT_EQ(a.send(ext), SendStatus::ok);
  auto rtr = frame(0x701, 0);
  rtr.remote = true;
  rtr.length = 1;
  ASSERT_EQ(a.send(rtr), SendStatus::ok);
  CanFrame f;
  ASSERT_TRUE(receive_within(b, f, 2000));
  EXPECT_EQ(f.id, 0x181u);
  EXPECT_EQ(f.length, 3);
  EXPECT_EQ(f.data[2], 0xA2);
  // Kernel receive time, on the wall clock.
  const auto stamp = std::chrono::system_clock::time_point(
      std::chrono::duration_cast<std::chrono::system_clock::duration>(
          std::chrono::nanoseconds(f.timestamp_ns)));
  EXPECT_GE(stamp, before - std::chrono::seconds(1));
  EXPECT_LE(stamp, std::chrono::system_clock::now() + std::chrono::seconds(1));
  ASSERT_TRUE(receive_within(b, f, 2000));
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 0x18FF0001u);
  ASSERT_TRUE(receive_within(b, f, 2000));
  EXPECT_TRUE(f.remote);
  EXPECT_EQ(f.id, 0x701u);
  EXPECT_FALSE(a.receive(f));  // a socket does not hear itself
  // CAN FD frames need the option.
  auto fd = frame(0x123, 12);
  fd.fd = true;
  EXPECT_EQ(a.send(fd), SendStatus::invalid);
}

TEST(SocketCanBus, FiltersChosenAtConstruction) {
  SKIP_WITHOUT_VCAN0();
  SocketCanBus a("vcan0");
  SocketCanBus b("vcan0",
                 {.fd = false, .filters = {{0x180, 0x780, false}, {0x18FF0000, 0x1FFF0000, true}}});
  a.open();
  b.open();
  for (const auto& f : {frame(0x181, 1), frame(0x281, 1), frame(0x18FF0001, 1, true),
                        frame(0x18FE0001, 1, true), frame(0x182, 1), frame(0x181, 1, true)}) {
    ASSERT_EQ(a.send(f), SendStatus::ok);
  }
  (void)a.send(frame(0x18F, 2));  // the last one, to know when to stop
  std::vector<std::uint32_t> got;
  CanFrame f;
  while (receive_within(b, f, 2000)) {
    got.push_back(f.id | (f.extended ? kCanEffFlag : 0));
    if (f.id == 0x18F) break;
  }
  EXPECT_EQ(got, (std::vector<std::uint32_t>{0x181, 0x18FF0001 | kCanEffFlag, 0x182, 0x18F}));
}

TEST(SocketCanBus, CanFdOnVcan0) {
  SKIP_WITHOUT_VCAN0();
  if (vcan0_mtu() != CANFD_MTU) GTEST_SKIP() << "vcan0 has MTU 16: CAN FD test skipped";
  SocketCanBus a("vcan0", {.fd = true, .filters = {}}), b("vcan0", {.fd = true, .filters = {}});
  a.open();
  b.open();
  auto fd = frame(0x123, 64);
  fd.fd = true;
  fd.fd_flags = kCanFdBrs;
  ASSERT_EQ(a.send(fd), SendStatus::ok);
  ASSERT_EQ(a.send(frame(0x124, 2)), SendStatus::ok);  // classic frames still go
  CanFrame f;
  ASSERT_TRUE(receive_within(b, f, 2000));
  EXPECT_TRUE(f.fd);
  EXPECT_EQ(f.fd_flags & kCanFdBrs, kCanFdBrs);
  EXPECT_EQ(f.length, 64);
  EXPECT_EQ(f.data[63], static_cast<std::uint8_t>(0xA0 + 63));
  ASSERT_TRUE(receive_within(b, f, 2000));
  EXPECT_FALSE(f.fd);
  EXPECT_EQ(f.id, 0x124u);
}

}  // namespace
