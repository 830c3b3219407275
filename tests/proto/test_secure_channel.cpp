#include <random>
#include <vector>

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include "common/clock.hpp"
#include "proto/secure_channel.hpp"
#include "support/link_fixtures.hpp"

namespace {

using google::protobuf::util::MessageDifferencer;
using vvs::proto::PeerRole;
using vvs::proto::SecureReceiver;
using vvs::proto::SecureSender;
using vvs::proto::Verdict;
using Bytes = std::vector<std::uint8_t>;

constexpr std::size_t kMax = 1400;

std::uint64_t session_at(std::uint64_t ms, std::uint16_t r = 1) {
  return vvs::proto::make_session_id(ms, r);
}

Bytes seal(SecureSender& s, vvs::v1::Envelope e) {
  const auto d = s.seal(e);
  return {d.begin(), d.end()};
}

struct Link : ::testing::Test {
  vvs::proto::SharedKey key = vvs::test::key_of(3);
  SecureReceiver rx{key, PeerRole::host, kMax};
  vvs::v1::Envelope out;
  Verdict accept(const Bytes& d) { return rx.accept(d, out).verdict; }
};

TEST_F(Link, EveryMessageRoundTrips) {
  SecureSender tx(key, PeerRole::host, kMax);
  for (const auto& msg :
       {vvs::test::full_command(), vvs::test::full_telemetry(), vvs::test::full_heartbeat()}) {
    auto sent = msg;
    const auto d = seal(tx, sent);
    ASSERT_FALSE(d.empty());
    ASSERT_EQ(accept(d), Verdict::ok);
    EXPECT_EQ(out.schema_version(), vvs::v1::SCHEMA_VERSION_CURRENT);
    sent.set_schema_version(vvs::v1::SCHEMA_VERSION_CURRENT);
    EXPECT_TRUE(MessageDifferencer::Equals(out, sent)) << out.DebugString();
  }
  EXPECT_EQ(rx.count(Verdict::ok), 3u);
  EXPECT_EQ(rx.rejected_total(), 0u);
}

TEST_F(Link, SequenceAdvancesPerDatagram) {
  SecureSender tx(key, PeerRole::host, kMax, session_at(1000));
  EXPECT_EQ(tx.next_sequence(), 1u);
  seal(tx, vvs::test::full_command());
  seal(tx, vvs::test::full_command());
  EXPECT_EQ(tx.next_sequence(), 3u);
}

TEST_F(Link, ReplayIsRefused) {
  SecureSender tx(key, PeerRole::host, kMax, session_at(1000));
  const auto first = seal(tx, vvs::test::full_command(1));
  const auto second = seal(tx, vvs::test::full_command(2));
  EXPECT_EQ(accept(first), Verdict::ok);
  EXPECT_EQ(accept(first), Verdict::replayed);
  EXPECT_EQ(accept(second), Verdict::ok);
  EXPECT_EQ(accept(first), Verdict::replayed);  // older than the last: also a replay
  EXPECT_EQ(accept(second), Verdict::replayed);
  EXPECT_TRUE(out.body_case() == vvs::v1::Envelope::BODY_NOT_SET);  // cleared on rejection
  EXPECT_EQ(rx.count(Verdict::replayed), 3u);
}

TEST_F(Link, ReorderedDatagramsAreDroppedNotAccepted) {
  SecureSender tx(key, PeerRole::host, kMax, session_at(1000));
  const auto a = seal(tx, vvs::test::full_command(1));
  const auto b = seal(tx, vvs::test::full_command(2));
  EXPECT_EQ(accept(b), Verdict::ok);
  EXPECT_EQ(accept(a), Verdict::replayed);
}

TEST_F(Link, RestartedSenderStartsANewSessionAndRetiresTheOld) {
  SecureSender old_tx(key, PeerRole::host, kMax, session_at(1000));
  const auto o1 = seal(old_tx, vvs::test::full_command(1));
  const auto o2 = seal(old_tx, vvs::test::full_command(2));
  const auto o3 = seal(old_tx, vvs::test::full_command(3));
  ASSERT_EQ(accept(o1), Verdict::ok);
  ASSERT_EQ(accept(o2), Verdict::ok);

  // The restart: a later session id, sequence back at 1.
  SecureSender new_tx(key, PeerRole::host, kMax, session_at(5000));
  const auto n1 = seal(new_tx, vvs::test::full_command(1));
  const auto r = rx.accept(n1, out);
  EXPECT_EQ(r.verdict, Verdict::ok);
  EXPECT_TRUE(r.new_session);

  // Anything of the old session, even never-seen sequence numbers, is refused now.
  EXPECT_EQ(accept(o3), Verdict::stale_session);
  EXPECT_EQ(accept(o1), Verdict::stale_session);
  EXPECT_EQ(accept(seal(new_tx, vvs::test::full_command(2))), Verdict::ok);
}

TEST_F(Link, SameMillisecondOtherSessionIsStale) {
  SecureSender a(key, PeerRole::host, kMax, session_at(1000, 1));
  SecureSender b(key, PeerRole::host, kMax, session_at(1000, 2));
  EXPECT_EQ(accept(seal(a, vvs::test::full_command())), Verdict::ok);
  EXPECT_EQ(accept(seal(b, vvs::test::full_command())), Verdict::stale_session);
}

TEST_F(Link, ForgedNewSessionCannotDisplaceTheSender) {
  SecureSender tx(key, PeerRole::host, kMax, session_at(1000));
  ASSERT_EQ(accept(seal(tx, vvs::test::full_command(1))), Verdict::ok);
  // A forger without the key claims a much later session.
  SecureSender forger(vvs::test::key_of(3 + 100), PeerRole::host, kMax, session_at(99999));
  auto forged = seal(forger, vvs::test::full_command(1));
  // Give it the right key id so it reaches the MAC check.
  vvs::test::set_key_id(forged, key.id());
  EXPECT_EQ(accept(forged), Verdict::bad_mac);
  // The genuine session is undisturbed.
  EXPECT_EQ(accept(seal(tx, vvs::test::full_command(2))), Verdict::ok);
}

TEST_F(Link, FutureSessionIsRefusedAndCannotLockOutTheSender) {
  const auto now_ms = static_cast<std::uint64_t>(vvs::wall_time_ns() / 1'000'000);
  SecureSender tx(key, PeerRole::host, kMax, session_at(now_ms));
  ASSERT_EQ(accept(seal(tx, vvs::test::full_command(1))), Verdict::ok);
  // An authentic sender whose clock ran an hour ahead (or a replay of one).
  SecureSender ahead(key, PeerRole::host, kMax, session_at(now_ms + 3'600'000));
  EXPECT_EQ(accept(seal(ahead, vvs::test::full_command(1))), Verdict::future_session);
  // The genuine session carries on, and a restart of it is still accepted.
  EXPECT_EQ(accept(seal(tx, vvs::test::full_command(2))), Verdict::ok);
  SecureSender restarted(key, PeerRole::host, kMax, session_at(now_ms + 1));
  EXPECT_EQ(accept(seal(restarted, vvs::test::full_command(1))), Verdict::ok);
  // Within the tolerance (a few seconds of clock offset) a session is fine.
  SecureSender skewed(key, PeerRole::host, kMax, session_at(now_ms + 5'000));
  EXPECT_EQ(accept(seal(skewed, vvs::test::full_command(1))), Verdict::ok);
}

TEST_F(Link, ReflectedDatagramIsRefused) {
  // The controller's own telemetry sent back to it, or a host datagram echoed to the host.
  SecureSender controller(key, PeerRole::controller, kMax, session_at(1000));
  EXPECT_EQ(accept(seal(controller, vvs::test::full_telemetry())), Verdict::wrong_sender);
}

TEST_F(Link, AuthenticButUnparsablePayload) {
  vvs::proto::DatagramHeader h;
  h.key_id = key.id();
  h.session_id = session_at(1000);
  h.sequence = 1;
  const std::uint8_t garbage[] = {0xff, 0xff, 0xff, 0xff, 0x0f};
  Bytes d(vvs::proto::kOverheadBytes + sizeof garbage);
  ASSERT_GT(vvs::proto::seal(key, h, garbage, d), 0u);
  EXPECT_EQ(accept(d), Verdict::bad_payload);

  // An empty envelope (no body) is not a message either.
  h.sequence = 2;
  Bytes empty(vvs::proto::kOverheadBytes);
  ASSERT_GT(vvs::proto::seal(key, h, {}, empty), 0u);
  EXPECT_EQ(accept(empty), Verdict::bad_payload);
}

TEST_F(Link, WrongSchemaVersion) {
  auto e = vvs::test::full_command();
  e.set_schema_version(static_cast<vvs::v1::SchemaVersion>(2));
  std::string payload = e.SerializeAsString();
  vvs::proto::DatagramHeader h;
  h.key_id = key.id();
  h.session_id = session_at(1000);
  h.sequence = 1;
  Bytes d(vvs::proto::kOverheadBytes + payload.size());
  ASSERT_GT(vvs::proto::seal(
                key, h, {reinterpret_cast<const std::uint8_t*>(payload.data()), payload.size()}, d),
            0u);
  EXPECT_EQ(accept(d), Verdict::wrong_schema);
}

TEST_F(Link, TooLargeMessageIsNotSentAndKeepsTheSequence) {
  SecureSender tx(key, PeerRole::host, 200, session_at(1000));
  auto e = vvs::test::full_telemetry();
  for (int i = 0; i < 20; ++i) *e.mutable_telemetry()->add_faults() = e.telemetry().faults(0);
  EXPECT_TRUE(tx.seal(e).empty());
  EXPECT_EQ(tx.next_sequence(), 1u);
}

TEST_F(Link, RejectedDatagramsAreCountedPerReason) {
  SecureSender tx(key, PeerRole::host, kMax, session_at(1000));
  const auto good = seal(tx, vvs::test::full_command(1));
  accept(good);
  accept(good);
  accept(Bytes(3, 0));
  vvs::v1::RejectCounts counts;
  rx.fill(counts);
  EXPECT_EQ(counts.replayed(), 1u);
  EXPECT_EQ(counts.truncated(), 1u);
  EXPECT_EQ(counts.bad_mac(), 0u);
  EXPECT_EQ(rx.rejected_total(), 2u);
  EXPECT_EQ(rx.count(Verdict::ok), 1u);
}

TEST_F(Link, MutatedGenuineDatagramsAreNeverAccepted) {
  std::mt19937 rng(7);
  SecureSender tx(key, PeerRole::host, kMax, session_at(1000));
  for (int trial = 0; trial < 5000; ++trial) {
    auto d = seal(tx, vvs::test::full_command(static_cast<std::uint64_t>(trial)));
    // 1 to 4 distinct bytes, each changed (edits at one index could cancel out).
    const auto edits = 1 + rng() % 4;
    const auto first = rng() % d.size();
    for (std::size_t k = 0; k < edits; ++k) {
      auto flip = static_cast<std::uint8_t>(rng());
      if (flip == 0) flip = 1;
      d[(first + k * 37) % d.size()] ^= flip;
    }
    ASSERT_NE(accept(d), Verdict::ok) << "trial " << trial;
  }
}

}  // namespace
