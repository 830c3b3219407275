// Cost of the authenticated link per datagram: sealing, accepting, refusing
// forgeries and junk, and a one-way trip over loopback UDP with real sockets.
// Figures and the command that made them: docs/benchmarks.md.
#include <vector>

#include <benchmark/benchmark.h>

#include "proto/secure_endpoint.hpp"
#include "support/link_fixtures.hpp"

namespace {

using vvs::proto::PeerRole;
using vvs::proto::SecureReceiver;
using vvs::proto::SecureSender;

constexpr std::size_t kMax = 1400;

void BM_SealCommand(benchmark::State& state) {
  SecureSender tx(vvs::test::key_of(1), PeerRole::host, kMax);
  auto env = vvs::test::full_command();
  for (auto _ : state) benchmark::DoNotOptimize(tx.seal(env).data());
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(tx.seal(env).size()));
}
BENCHMARK(BM_SealCommand);

void BM_AcceptCommand(benchmark::State& state) {
  const auto key = vvs::test::key_of(1);
  SecureSender tx(key, PeerRole::host, kMax);
  std::vector<std::vector<std::uint8_t>> datagrams;
  for (int i = 0; i < 4096; ++i) {
    auto env = vvs::test::full_command();
    const auto d = tx.seal(env);
    datagrams.emplace_back(d.begin(), d.end());
  }
  vvs::v1::Envelope out;
  std::size_t i = 0;
  auto rx = std::make_unique<SecureReceiver>(key, PeerRole::host, kMax);
  for (auto _ : state) {
    if (i == datagrams.size()) {  // fresh receiver so sequences are new again
      state.PauseTiming();
      rx = std::make_unique<SecureReceiver>(key, PeerRole::host, kMax);
      i = 0;
      state.ResumeTiming();
    }
    if (rx->accept(datagrams[i++], out).verdict != vvs::proto::Verdict::ok) {
      state.SkipWithError("genuine datagram refused");
    }
  }
}
BENCHMARK(BM_AcceptCommand);

void BM_RefuseForgedMac(benchmark::State& state) {
  const auto key = vvs::test::key_of(1);
  SecureSender tx(key, PeerRole::host, kMax);
  auto env = vvs::test::full_command();
  const auto s = tx.seal(env);
  std::vector<std::uint8_t> forged(s.begin(), s.end());
  forged.back() ^= 1;
  SecureReceiver rx(key, PeerRole::host, kMax);
  vvs::v1::Envelope out;
  for (auto _ : state) benchmark::DoNotOptimize(rx.accept(forged, out).verdict);
}
BENCHMARK(BM_RefuseForgedMac);

void BM_RefuseJunk(benchmark::State& state) {
  SecureReceiver rx(vvs::test::key_of(1), PeerRole::host, kMax);
  const std::vector<std::uint8_t> junk(500, 0x5a);
  vvs::v1::Envelope out;
  for (auto _ : state) benchmark::DoNotOptimize(rx.accept(junk, out).verdict);
}
BENCHMARK(BM_RefuseJunk);

// Seal, sendto, poll+recvfrom, accept: what one command costs end to end on one host.
void BM_LoopbackOneWay(benchmark::State& state) {
  const auto key = vvs::test::key_of(1);
  using vvs::proto::UdpAddress;
  vvs::proto::SecureEndpoint host(
      key, {UdpAddress::resolve("127.0.0.1", 0), PeerRole::host, PeerRole::controller, kMax});
  vvs::proto::SecureEndpoint controller(
      key, {UdpAddress::resolve("127.0.0.1", 0), PeerRole::controller, PeerRole::host, kMax});
  const auto to = controller.local_address();
  auto env = vvs::test::full_command();
  vvs::proto::SecureEndpoint::Received in;
  for (auto _ : state) {
    host.send(env, to);
    if (!controller.receive(1000, in)) state.SkipWithError("datagram lost on loopback");
  }
}
BENCHMARK(BM_LoopbackOneWay)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
