#include <gtest/gtest.h>

#include "hw/can/socketcand_codec.hpp"

namespace {

using vvs::can::CanFrame;

TEST(SocketcandCodec, SendAndFrameRoundTrip) {
  CanFrame f;
  f.id = 0x181;
  f.length = 3;
  f.data[0] = 0x11;
  f.data[1] = 0xAB;
  f.data[2] = 0x00;
  f.timestamp_ns = 1'680'000'000'123'456'000;
  EXPECT_EQ(vvs::can::format_send(f), "< send 181 3 11 AB 00 >");
  EXPECT_EQ(vvs::can::format_frame(f), "< frame 181 1680000000.123456 11AB00 >");
  CanFrame back;
  ASSERT_FALSE(vvs::can::parse_send("send 181 3 11 AB 00", back));
  EXPECT_EQ(back.id, 0x181u);
  EXPECT_EQ(back.length, 3);
  EXPECT_EQ(back.data[1], 0xAB);
  ASSERT_FALSE(vvs::can::parse_frame("frame 181 1680000000.123456 11AB00", back));
  EXPECT_EQ(back.timestamp_ns, f.timestamp_ns);
  EXPECT_EQ(back.data[2], 0x00);
  // The example python-can's own tests use.
  ASSERT_FALSE(vvs::can::parse_frame("frame 123 1680000000.0 01020304", back));
  EXPECT_EQ(back.id, 0x123u);
  EXPECT_EQ(back.length, 4);
  EXPECT_EQ(back.data[3], 4);
}

TEST(SocketcandCodec, ExtendedRemoteAndEmptyFrames) {
  CanFrame f;
  f.id = 0x1ABCDEF;
  f.extended = true;
  EXPECT_EQ(vvs::can::format_send(f), "< send 01ABCDEF 0 >");
  CanFrame back;
  ASSERT_FALSE(vvs::can::parse_send("send 01ABCDEF 0", back));
  EXPECT_TRUE(back.extended);
  EXPECT_EQ(back.id, 0x1ABCDEFu);
  ASSERT_FALSE(vvs::can::parse_send("send 40000123 0", back));  // RTR flag in the id
  EXPECT_TRUE(back.remote);
  ASSERT_FALSE(vvs::can::parse_frame("frame 701 12.5", back));  // no data: heartbeat-like
  EXPECT_EQ(back.length, 0);
  EXPECT_EQ(back.timestamp_ns, 12'500'000'000);
}

TEST(SocketcandCodec, MalformedCommandsAreRefusedWithAReason) {
  CanFrame f;
  EXPECT_EQ(*vvs::can::parse_send("send 800 0", f), "standard CAN id above 0x7FF");
  EXPECT_EQ(*vvs::can::parse_send("send 12G 0", f), "bad CAN id '12G'");
  EXPECT_EQ(*vvs::can::parse_send("send 123 9 1 2 3 4 5 6 7 8 9", f), "bad length '9' (0..8)");
  EXPECT_EQ(*vvs::can::parse_send("send 123 2 11", f), "length 2 but 1 data bytes");
  EXPECT_EQ(*vvs::can::parse_send("send 123 1 111", f), "bad data byte '111'");
  EXPECT_TRUE(vvs::can::parse_send("sned 123 0", f).has_value());
  EXPECT_TRUE(vvs::can::parse_frame("frame 123 abc 00", f).has_value());
  EXPECT_TRUE(vvs::can::parse_frame("frame 123 1.0 0", f).has_value());
}

TEST(SocketcandCodec, FramerSplitsAStreamAndDropsGarbage) {
  vvs::can::SocketcandFramer fr;
  fr.feed("junk< hi >< open ca");
  EXPECT_EQ(fr.next(), "hi");
  EXPECT_FALSE(fr.next());
  fr.feed("n0 ><   rawmode   >< >x");
  EXPECT_EQ(fr.next(), "open can0");
  EXPECT_EQ(fr.next(), "rawmode");
  EXPECT_FALSE(fr.next());
  EXPECT_EQ(fr.dropped_bytes(), 5u);  // "junk" and "x"
  // A bracket never closed cannot grow without bound.
  fr.feed("<" + std::string(2000, 'a'));
  EXPECT_FALSE(fr.next());
  fr.feed("< echo >");
  EXPECT_EQ(fr.next(), "echo");
}

}  // namespace
