#include <gtest/gtest.h>

#include "host/capture/stereo_pairer.hpp"
#include "host/server/frame_mailbox.hpp"

namespace {

using vvs::capture::StereoFrame;
using vvs::capture::StereoPairer;

constexpr std::int64_t kMs = 1'000'000;

// An image whose one pixel says which frame it came from.
cv::Mat tagged(int tag) {
  return cv::Mat(2, 2, CV_8UC1, cv::Scalar(tag));
}

TEST(StereoPairer, PairsFramesWithinTheSkew) {
  StereoPairer p(5 * kMs);
  StereoFrame f;
  p.push(0, tagged(1), 100 * kMs);
  EXPECT_FALSE(p.pop(f)) << "no right frame yet";
  p.push(1, tagged(2), 104 * kMs);
  ASSERT_TRUE(p.pop(f));
  EXPECT_EQ(f.left.at<std::uint8_t>(0, 0), 1);
  EXPECT_EQ(f.right.at<std::uint8_t>(0, 0), 2);
  EXPECT_EQ(f.left_time_ns, 100 * kMs);
  EXPECT_EQ(f.right_time_ns, 104 * kMs);
  EXPECT_EQ(f.capture_time_ns(), 104 * kMs);
  EXPECT_EQ(f.index, 1u);
  EXPECT_EQ(p.dropped_skew(), 0u);
}

TEST(StereoPairer, DropsAndCountsAFrameWhosePartnerWasLost) {
  // 25 frames/s; the right camera loses its frame at 140 ms.
  StereoPairer p(5 * kMs);
  StereoFrame f;
  p.push(0, tagged(10), 100 * kMs);
  p.push(1, tagged(20), 101 * kMs);
  p.push(0, tagged(11), 140 * kMs);
  p.push(0, tagged(12), 180 * kMs);
  p.push(1, tagged(22), 181 * kMs);
  std::vector<int> lefts, rights;
  while (p.pop(f)) {
    lefts.push_back(f.left.at<std::uint8_t>(0, 0));
    rights.push_back(f.right.at<std::uint8_t>(0, 0));
  }
  EXPECT_EQ(lefts, (std::vector<int>{10, 12}));
  EXPECT_EQ(rights, (std::vector<int>{20, 22}));
  EXPECT_EQ(p.dropped_skew(), 1u) << "the unpaired left frame at 140 ms";
  EXPECT_EQ(p.pairs(), 2u);
}

TEST(StereoPairer, NeverPairsFramesFurtherApartThanTheSkew) {
  // Two free-running cameras at slightly different rates: whatever comes out is
  // within the skew, and every frame is either paired or counted as dropped.
  StereoPairer p(3 * kMs);
  StereoFrame f;
  int pushed = 0, paired = 0;
  for (int k = 0; k < 200; ++k) {
    p.push(0, tagged(0), k * 40 * kMs);
    p.push(1, tagged(1), k * 41 * kMs + 7 * kMs);
    pushed += 2;
    while (p.pop(f)) {
      ++paired;
      EXPECT_LE(std::abs(f.left_time_ns - f.right_time_ns), 3 * kMs);
    }
  }
  EXPECT_GT(paired, 0);
  EXPECT_GT(p.dropped_skew(), 0u);
  // The queues hold what is neither paired nor dropped yet: at most depth each.
  EXPECT_LE(pushed - 2 * paired - static_cast<int>(p.dropped_skew()), 8);
}

TEST(StereoPairer, RefusesFramesGoingBackInTimeAndBoundsItsQueues) {
  StereoPairer p(5 * kMs, 2);
  StereoFrame f;
  p.push(0, tagged(1), 100 * kMs);
  p.push(0, tagged(2), 90 * kMs);  // a clock step back: never paired
  EXPECT_EQ(p.dropped_skew(), 1u);
  p.push(0, tagged(3), 140 * kMs);
  p.push(0, tagged(4), 180 * kMs);  // the queue holds 2: the oldest goes
  EXPECT_EQ(p.dropped_skew(), 2u);
  p.push(1, tagged(9), 141 * kMs);
  ASSERT_TRUE(p.pop(f));
  EXPECT_EQ(f.left.at<std::uint8_t>(0, 0), 3);
  EXPECT_THROW(StereoPairer(-1), std::invalid_argument);
  EXPECT_THROW(p.push(2, tagged(0), 0), std::invalid_argument);
}

TEST(FrameMailbox, NewestWinsAndOverwritesAreCounted) {
  vvs::server::FrameMailbox box;
  StereoFrame in, out;
  for (int k = 1; k <= 3; ++k) {
    in.index = static_cast<std::uint64_t>(k);
    in.left = tagged(k);
    box.put(in);
  }
  ASSERT_EQ(box.take(out, 0.01), vvs::capture::ReadStatus::frame);
  EXPECT_EQ(out.index, 3u);
  EXPECT_EQ(out.left.at<std::uint8_t>(0, 0), 3);
  EXPECT_EQ(box.overwritten(), 2u);
  EXPECT_EQ(box.take(out, 0.01), vvs::capture::ReadStatus::timeout);
  in.index = 4;
  box.put(in);
  box.close(vvs::capture::ReadStatus::end);
  EXPECT_EQ(box.take(out, 0.01), vvs::capture::ReadStatus::frame) << "a pair before the end";
  EXPECT_EQ(out.index, 4u);
  EXPECT_EQ(box.take(out, 0.01), vvs::capture::ReadStatus::end);
}

}  // namespace
