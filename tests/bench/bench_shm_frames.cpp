// Shared-memory stereo frames (proto/shm_frames.hpp): publishing a 640x480 pair,
// reading and copying it out, the plain-memcpy floor of the same bytes, the fixed cost
// of a publish (a tiny frame: mostly the FUTEX_WAKE), and the hand-off to a reader that
// sleeps in wait_next (publish, wake-up, copy). Figures and the command that made them:
// docs/benchmarks.md.
#include <atomic>
#include <cstring>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>
#include <unistd.h>

#include "proto/shm_frames.hpp"

namespace {

using vvs::proto::ShmFrame;
using vvs::proto::ShmFrameReader;
using vvs::proto::ShmFrameWriter;
using vvs::proto::ShmReadStatus;

std::string bench_name() {
  return "/vvs-frames-bench-" + std::to_string(::getpid());
}

void publish(benchmark::State& state, int width, int height) {
  auto w = ShmFrameWriter::create(bench_name(), width, height, 4);
  const auto n = std::size_t(width) * std::size_t(height);
  std::vector<std::uint8_t> left(n, 10), right(n, 20);
  std::int64_t t = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(w.publish(left.data(), right.data(), std::size_t(width), t, t + 1));
    ++t;
  }
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(2 * n));
}

void BM_Publish640x480(benchmark::State& state) {
  publish(state, 640, 480);
}
void BM_PublishTiny8x8(benchmark::State& state) {
  publish(state, 8, 8);
}

// One publish per iteration outside the timed part, then the timed wait_next(0): the
// seqlock read and copy of both images into a prepared ShmFrame.
void BM_ReadCopy640x480(benchmark::State& state) {
  const std::string name = bench_name();
  auto w = ShmFrameWriter::create(name, 640, 480, 4);
  auto r = ShmFrameReader::open(name);
  std::vector<std::uint8_t> left(640 * 480, 10), right(640 * 480, 20);
  ShmFrame f;
  r.prepare(f);
  std::int64_t t = 0;
  for (auto _ : state) {
    state.PauseTiming();
    w.publish(left.data(), right.data(), 640, t, t + 1);
    ++t;
    state.ResumeTiming();
    if (r.wait_next(0, f) != ShmReadStatus::frame) state.SkipWithError("no frame");
    benchmark::DoNotOptimize(f.pixels.data());
  }
  state.SetBytesProcessed(std::int64_t(state.iterations()) * 2 * 640 * 480);
}

// The floor: memcpy of the same two images between private buffers.
void BM_MemcpyPair640x480(benchmark::State& state) {
  std::vector<std::uint8_t> src(2 * 640 * 480, 10), dst(2 * 640 * 480);
  for (auto _ : state) {
    std::memcpy(dst.data(), src.data(), src.size());
    benchmark::DoNotOptimize(dst.data());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(src.size()));
}

// Publish, then spin until a reader thread sleeping in wait_next has woken and copied
// that frame: the latency from publish() to the frame in the reader's buffer.
void BM_HandOff640x480(benchmark::State& state) {
  const std::string name = bench_name();
  std::atomic<std::uint64_t> copied{0};  // index + 1 of the last frame the reader has
  std::optional<ShmFrameWriter> w(ShmFrameWriter::create(name, 640, 480, 4));
  auto r = ShmFrameReader::open(name);
  std::thread reader([&] {
    ShmFrame f;
    r.prepare(f);
    ShmReadStatus s;
    while ((s = r.wait_next(1000, f)) != ShmReadStatus::writer_closed) {
      if (s == ShmReadStatus::frame) copied.store(f.index + 1, std::memory_order_release);
    }
  });
  std::vector<std::uint8_t> left(640 * 480, 10), right(640 * 480, 20);
  std::int64_t t = 0;
  for (auto _ : state) {
    const std::uint64_t index = w->publish(left.data(), right.data(), 640, t, t + 1);
    ++t;
    while (copied.load(std::memory_order_acquire) != index + 1) {
    }
  }
  w.reset();  // closed: the reader thread ends
  reader.join();
}

#define VVS_SHM_BENCHMARK(fn) \
  BENCHMARK(fn)->Repetitions(5)->ReportAggregatesOnly()->Unit(benchmark::kMicrosecond)

VVS_SHM_BENCHMARK(BM_Publish640x480);
VVS_SHM_BENCHMARK(BM_ReadCopy640x480);
VVS_SHM_BENCHMARK(BM_MemcpyPair640x480);
VVS_SHM_BENCHMARK(BM_PublishTiny8x8);
VVS_SHM_BENCHMARK(BM_HandOff640x480)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
