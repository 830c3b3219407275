#include <gtest/gtest.h>

#include "common/rate_limiter.hpp"

namespace {

TEST(RateLimiter, OnePerIntervalAndCountsTheRest) {
  vvs::RateLimiter limiter(1000);
  std::uint64_t suppressed = 99;
  EXPECT_TRUE(limiter.allow(0, suppressed));
  EXPECT_EQ(suppressed, 0u);
  for (int t = 1; t < 1000; t += 100) EXPECT_FALSE(limiter.allow(t, suppressed));
  EXPECT_TRUE(limiter.allow(1000, suppressed));
  EXPECT_EQ(suppressed, 10u);
  EXPECT_FALSE(limiter.allow(1999, suppressed));
  EXPECT_TRUE(limiter.allow(5000, suppressed));
  EXPECT_EQ(suppressed, 1u);
}

}  // namespace
