#include <random>

#include <gtest/gtest.h>

#include "host/server/cycle_average.hpp"

namespace {

TEST(CycleAverage, InitialValueUntilTwoFrames) {
  vvs::server::CycleAverage avg(10, 0.01);
  EXPECT_DOUBLE_EQ(avg.seconds(), 0.01);
  avg.tick(1'000'000'000);
  EXPECT_DOUBLE_EQ(avg.seconds(), 0.01);
  avg.tick(1'020'000'000);
  EXPECT_DOUBLE_EQ(avg.seconds(), 0.02);
}

TEST(CycleAverage, AveragesTheLastWindowOfJitteredFrames) {
  vvs::server::CycleAverage avg(8, 0.01);
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::int64_t> jitter(-5'000'000, 5'000'000);  // ±50 % of 10 ms
  std::int64_t t = 0;
  std::vector<double> cycles;
  avg.tick(t);
  for (int i = 0; i < 100; ++i) {
    const auto dt = 10'000'000 + jitter(rng);
    t += dt;
    avg.tick(t);
    cycles.push_back(static_cast<double>(dt) * 1e-9);
  }
  double expected = 0;
  for (int i = 92; i < 100; ++i) expected += cycles[static_cast<std::size_t>(i)] / 8.0;
  EXPECT_NEAR(avg.seconds(), expected, 1e-12);
  EXPECT_EQ(avg.samples(), 8u);
}

}  // namespace
