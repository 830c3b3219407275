#include <random>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "proto/datagram.hpp"
#include "support/link_fixtures.hpp"

namespace {

using vvs::proto::DatagramHeader;
using vvs::proto::kOverheadBytes;
using vvs::proto::PeerRole;
using vvs::proto::Verdict;

std::vector<std::uint8_t> seal_text(const vvs::proto::SharedKey& key, std::string_view text,
                                    DatagramHeader h = {}) {
  h.key_id = key.id();
  std::vector<std::uint8_t> out(kOverheadBytes + text.size());
  const auto n = vvs::proto::seal(
      key, h, {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()}, out);
  EXPECT_EQ(n, out.size());
  return out;
}

Verdict verdict_of(const std::vector<std::uint8_t>& d, std::size_t max = 1400) {
  return vvs::proto::open(vvs::test::key_of(1), d, max).verdict;
}

TEST(Datagram, RoundTripKeepsHeaderAndPayload) {
  const auto key = vvs::test::key_of(1);
  DatagramHeader h;
  h.sender = PeerRole::controller;
  h.session_id = 0x0123456789abcdefULL;
  h.sequence = 0xfedcba9876543210ULL;
  const auto d = seal_text(key, "payload", h);
  const auto o = vvs::proto::open(key, d, 1400);
  ASSERT_EQ(o.verdict, Verdict::ok);
  EXPECT_EQ(o.header.sender, PeerRole::controller);
  EXPECT_EQ(o.header.key_id, key.id());
  EXPECT_EQ(o.header.session_id, h.session_id);
  EXPECT_EQ(o.header.sequence, h.sequence);
  EXPECT_EQ(std::string(o.payload.begin(), o.payload.end()), "payload");
}

// The wire format of docs/protocol.md, byte for byte, as an independent
// implementation (Python's hashlib and hmac) made it: key bytes 00 01 .. 1f,
// host, session 0x0123456789abcdef, sequence 1, payload "hello".
TEST(Datagram, BytesOnTheWireAreTheDocumentedOnes) {
  const auto key = vvs::test::key_of(0);
  DatagramHeader h;
  h.sender = PeerRole::host;
  h.session_id = 0x0123456789abcdefULL;
  h.sequence = 1;
  const auto d = seal_text(key, "hello", h);
  std::string hex;
  for (const auto byte : d) {
    static constexpr char kDigits[] = "0123456789abcdef";
    hex += kDigits[byte >> 4];
    hex += kDigits[byte & 0xf];
  }
  EXPECT_EQ(hex,
            "56560101a474bb8b0123456789abcdef00000000000000010005"                // header
            "68656c6c6f"                                                          // payload
            "8e7979095eb03655108f894f86c770bda6369bc52f6904e175507fd06d386d0c");  // MAC
}

TEST(Datagram, EmptyPayloadIsFine) {
  EXPECT_EQ(verdict_of(seal_text(vvs::test::key_of(1), "")), Verdict::ok);
}

TEST(Datagram, SealRefusesTooSmallBuffer) {
  const auto key = vvs::test::key_of(1);
  std::vector<std::uint8_t> out(kOverheadBytes + 3);
  const std::uint8_t payload[4] = {1, 2, 3, 4};
  EXPECT_EQ(vvs::proto::seal(key, {}, payload, out), 0u);
}

TEST(Datagram, EachStructuralRejection) {
  const auto good = seal_text(vvs::test::key_of(1), "hello");
  EXPECT_EQ(verdict_of({}), Verdict::truncated);
  EXPECT_EQ(verdict_of({good.begin(), good.begin() + kOverheadBytes - 1}), Verdict::truncated);
  EXPECT_EQ(verdict_of(good, good.size() - 1), Verdict::oversized);

  auto magic = good;
  magic[0] = 'X';
  EXPECT_EQ(verdict_of(magic), Verdict::bad_magic);

  auto version = good;
  version[2] = 2;
  EXPECT_EQ(verdict_of(version), Verdict::bad_version);

  auto longer = good;
  longer.push_back(0);
  EXPECT_EQ(verdict_of(longer), Verdict::bad_length);
  auto shorter = good;
  shorter.pop_back();
  EXPECT_EQ(verdict_of(shorter), Verdict::bad_length);
}

TEST(Datagram, WrongKeyIsToldFromForgery) {
  const auto other = seal_text(vvs::test::key_of(9), "hello");
  EXPECT_EQ(verdict_of(other), Verdict::unknown_key);

  // Same key id, different MAC: a forgery (or corruption).
  auto forged = seal_text(vvs::test::key_of(1), "hello");
  forged.back() ^= 0x01;
  EXPECT_EQ(verdict_of(forged), Verdict::bad_mac);
}

TEST(Datagram, EveryFlippedBitIsCaught) {
  const auto good = seal_text(vvs::test::key_of(1), "servo command bytes");
  for (std::size_t i = 0; i < good.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      auto d = good;
      d[i] ^= static_cast<std::uint8_t>(1u << bit);
      EXPECT_NE(verdict_of(d), Verdict::ok) << "byte " << i << " bit " << bit;
    }
  }
}

TEST(Datagram, RandomBytesAreNeverAccepted) {
  std::mt19937 rng(12345);
  const auto key = vvs::test::key_of(1);
  for (int trial = 0; trial < 20000; ++trial) {
    std::vector<std::uint8_t> d(rng() % 200);
    for (auto& b : d) b = static_cast<std::uint8_t>(rng());
    // Half the trials get a plausible header so the MAC check is reached.
    if (trial % 2 == 0 && d.size() >= kOverheadBytes) {
      d[0] = 'V';
      d[1] = 'V';
      d[2] = 1;
      vvs::test::set_key_id(d, key.id());
      const auto n = d.size() - kOverheadBytes;
      d[24] = static_cast<std::uint8_t>(n >> 8);
      d[25] = static_cast<std::uint8_t>(n);
    }
    const auto v = vvs::proto::open(key, d, 1400).verdict;
    ASSERT_NE(v, Verdict::ok);
    if (trial % 2 == 0 && d.size() >= kOverheadBytes) {
      EXPECT_EQ(v, Verdict::bad_mac);
    }
  }
}

TEST(Datagram, VerdictNamesAreDistinct) {
  std::set<std::string_view> names;
  for (std::size_t i = 0; i < vvs::proto::kVerdictCount; ++i) {
    names.insert(vvs::proto::to_string(static_cast<Verdict>(i)));
  }
  EXPECT_EQ(names.size(), vvs::proto::kVerdictCount);
  EXPECT_FALSE(names.contains("unknown"));
}

}  // namespace
