// The production tick's own logic (ControlLoop): an ENABLE that comes while
// the drives are out waits for them, and reaches the core once they follow,
// or after kEnableWait, when the core refuses it by name.
#include <cstring>

#include <gtest/gtest.h>

#include "controller/control_loop.hpp"
#include "support/core_fixture.hpp"

namespace {

using vvs::controller::ControlLoop;
using vvs::controller::Fault;
using vvs::controller::Mode;
using vvs::controller::State;

// Loopback drives whose fault a re-enable may fail to clear: the drive that
// never comes back.
class StuckDrives final : public vvs::drives::DriveSystem {
 public:
  explicit StuckDrives(vvs::drives::LoopbackDrives& inner) : inner_(inner) {}
  bool clear_on_enable = false;
  int enable_requests = 0;
  void configure() override { inner_.configure(); }
  void activate() override { inner_.activate(); }
  vvs::drives::DriveStatus read(vvs::drives::DriveFeedback& out) noexcept override {
    return inner_.read(out);
  }
  vvs::drives::DriveStatus write(const vvs::kin::Joints& q) noexcept override {
    return inner_.write(q);
  }
  void request_enable() noexcept override {
    ++enable_requests;
    if (clear_on_enable) inner_.request_enable();
  }
  void deactivate() noexcept override { inner_.deactivate(); }
  std::string fault_text() const override { return inner_.fault_text(); }

 private:
  vvs::drives::LoopbackDrives& inner_;
};

struct ControlLoopTest : ::testing::Test {
  vvs::test::CoreRig rig;
  StuckDrives drives{rig.drives};
  vvs::controller::CommandQueue queue;
  vvs::controller::PublishedState published;
  ControlLoop loop{rig.core, drives, queue, published};
  vvs::rt::LoopStats stats;
  std::int64_t now_ns = 0;

  void tick() {
    loop.tick(now_ns, stats);
    ++stats.ticks;
    now_ns += 1'000'000;
  }
  // Enabled, then a drive fault the supervisor has seen.
  void enabled_then_drive_fault() {
    ASSERT_TRUE(queue.push(rig.make(Mode::enable)));
    for (int i = 0; i < 20; ++i) tick();
    ASSERT_EQ(rig.core.state().state, State::holding);
    rig.drives.inject_fault(true);
    for (int i = 0; i < 5; ++i) tick();
    ASSERT_EQ(rig.core.state().state, State::fault);
    ASSERT_EQ(rig.core.state().fault, Fault::drive);
  }
};

TEST_F(ControlLoopTest, AnEnableWaitsForTheDrivesAndReachesTheCoreOnceTheyFollow) {
  enabled_then_drive_fault();
  drives.clear_on_enable = true;
  ASSERT_TRUE(queue.push(rig.make(Mode::enable)));
  tick();
  EXPECT_EQ(drives.enable_requests, 1);
  for (int i = 0; i < 20; ++i) tick();
  EXPECT_EQ(rig.core.state().state, State::holding);
  EXPECT_EQ(rig.core.state().refusals, 0u);
}

TEST_F(ControlLoopTest, AnEnableTheDrivesNeverFollowIsRefusedByTheCoreAfterTheWait) {
  enabled_then_drive_fault();
  const auto enable = rig.make(Mode::enable);
  ASSERT_TRUE(queue.push(enable));
  const std::int64_t asked_ns = now_ns;
  tick();
  EXPECT_EQ(drives.enable_requests, 1);
  // Waiting: neither applied nor refused, for the whole wait.
  while (now_ns - asked_ns <= ControlLoop::kEnableWait) {
    tick();
    ASSERT_EQ(rig.core.state().refusals, 0u) << "refused " << (now_ns - asked_ns) / 1'000'000
                                             << " ms after the ENABLE, before the wait ended";
  }
  tick();
  const auto& s = rig.core.state();
  EXPECT_EQ(s.state, State::fault);
  EXPECT_EQ(s.refusals, 1u);
  EXPECT_EQ(s.refusal_sequence, enable.sequence);
  EXPECT_NE(std::strstr(s.refusal_detail, "the drives are not ready"), nullptr) << s.refusal_detail;
  EXPECT_EQ(drives.enable_requests, 1);  // asked once, not every tick
}

}  // namespace
