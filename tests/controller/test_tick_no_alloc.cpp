// The 1 ms tick (ServoCore with OTG and IK, the command queue and state buffer,
// the loop itself) must not allocate. Global operator new is replaced for this
// binary and counts while armed; Eigen's own malloc guard is armed too.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include "controller/core_fixture.hpp"
#include "controller/rt/rt_loop.hpp"
#include "controller/rt/spsc_queue.hpp"
#include "controller/rt/triple_buffer.hpp"
#include "support/counting_allocator.hpp"

namespace {

using vvs::controller::Mode;

struct Published {
  vvs::controller::CoreState core;
  std::uint64_t ticks = 0;
};

TEST(TickNoAllocation, AWholeSessionAllocatesNothing) {
  for (auto otg_mode : {vvs::otg::OtgMode::paper, vvs::otg::OtgMode::project}) {
    vvs::controller::CoreConfig cfg;
    cfg.otg.mode = otg_mode;
    vvs::test::CoreRig rig(cfg);
    // Commands are made up front: building them is the network thread's work.
    std::vector<vvs::controller::Command> script;
    script.push_back(rig.make(Mode::enable));
    for (int i = 0; i < 150; ++i)
      script.push_back(rig.make(Mode::servo, Eigen::Vector3d(0.001, -0.0005, 0.0003)));
    script.push_back(rig.make(Mode::servo, Eigen::Vector3d(std::nan(""), 0, 0)));  // -> fault
    script.push_back(rig.make(Mode::enable));
    script.push_back(rig.make(Mode::hold));

    vvs::rt::SpscQueue<vvs::controller::Command, 64> queue;
    vvs::rt::TripleBuffer<Published> state;
    vvs::rt::VirtualClock clock;
    vvs::rt::LoopStats stats;
    std::atomic<bool> stop{false};
    std::size_t next = 0;
    vvs::drives::DriveFeedback fb;
    vvs::controller::Command c;

    alloc_count::armed = true;
    Eigen::internal::set_is_malloc_allowed(false);
    vvs::rt::run_loop(clock, 1'000'000, stop, stats, [&](std::int64_t deadline) noexcept {
      // The "network": a command every 10 ms; after the NaN, a pause to finish the stop.
      const bool after_fault = next > 151;
      const std::uint64_t at = after_fault ? 2000 + (next - 152) * 10 : next * 10;
      if (next < script.size() && stats.ticks >= at) queue.push(script[next++]);
      rig.drives.read(fb);
      while (queue.pop(c)) rig.core.receive(c, deadline, fb);
      rig.drives.write(rig.core.tick(deadline, fb, nullptr));
      state.back().core = rig.core.state();
      state.back().ticks = stats.ticks;
      state.publish();
      if (stats.ticks == 3000) stop = true;
    });
    Eigen::internal::set_is_malloc_allowed(true);
    alloc_count::armed = false;
    EXPECT_EQ(alloc_count::allocations.exchange(0), 0) << "allocations during the session";
    // It did real work: moved, faulted on the NaN, re-enabled and held.
    EXPECT_GE(rig.core.state().commands_applied, 140u);
    EXPECT_EQ(rig.core.state().state, vvs::controller::State::holding);
    EXPECT_TRUE(state.update());
    EXPECT_EQ(stats.ticks, 3001u);
    EXPECT_EQ(next, script.size());
  }
  // The counter itself works.
  alloc_count::armed = true;
  auto* probe = new int(3);
  alloc_count::armed = false;
  delete probe;
  EXPECT_EQ(alloc_count::allocations.load(), 1);
}

}  // namespace
