// vvs-shm-play: plays a recorded stereo sequence (docs/sequences.md) into
// shared memory at its frame rate, as the cell simulator's cameras publish
// frames: a live camera for vision-server's `cameras: {source: shared_memory}`
// without the simulator, for bring-up and tests. --pause-at/--pause-ms stop
// the frames for a while (a camera dropout: the writer stays alive).
//   vvs-shm-play --sequence /tmp/pj --name /vvs-frames-cell --pause-at 20 --pause-ms 1500
#include <chrono>
#include <cstdio>
#include <thread>

#include <CLI/CLI.hpp>

#include "common/clock.hpp"
#include "common/process.hpp"
#include "host/capture/sequence.hpp"
#include "proto/shm_frames.hpp"

int main(int argc, char** argv) {
  CLI::App app{"vvs-shm-play: a recorded stereo sequence as shared-memory camera frames"};
  std::string sequence, name = "/vvs-frames-cell";
  int first = 0, frames = 0, pause_at = -1, pause_ms = 0;
  double start_delay_s = 0;
  bool loop = false;
  app.add_option("--sequence", sequence, "sequence folder (vvs-synth writes them)")->required();
  app.add_option("--name", name, "shared-memory object");
  app.add_option("--first", first, "first frame")->check(CLI::NonNegativeNumber);
  app.add_option("--frames", frames, "frames to play (0: all)")->check(CLI::NonNegativeNumber);
  app.add_flag("--loop", loop, "start again at the end (until SIGINT/SIGTERM)");
  app.add_option("--pause-at", pause_at, "before this frame, publish nothing for --pause-ms");
  app.add_option("--pause-ms", pause_ms, "length of the pause")->check(CLI::Range(0, 600'000));
  app.add_option("--start-delay", start_delay_s,
                 "seconds between creating the object and the first frame")
      ->check(CLI::Range(0.0, 600.0));
  CLI11_PARSE(app, argc, argv);
  vvs::install_stop_signals();
  try {
    const vvs::capture::SequenceReader seq(sequence);
    const int last = frames > 0 ? std::min(seq.frames(), first + frames) : seq.frames();
    if (first >= last) throw std::runtime_error("no frames to play");
    auto writer =
        vvs::proto::ShmFrameWriter::create(name, seq.rig().left.width, seq.rig().left.height);
    std::printf("vvs-shm-play: %s -> %s (%d frames at %.1f frames/s)\n", sequence.c_str(),
                writer.name().c_str(), last - first, seq.info().fps);
    std::fflush(stdout);
    const auto sleep_until = [&](std::int64_t due_ns) {
      while (!vvs::stop_requested()) {
        const std::int64_t left = due_ns - vvs::monotonic_ns();
        if (left <= 0) return;
        writer.heartbeat();
        std::this_thread::sleep_for(
            std::chrono::nanoseconds(std::min<std::int64_t>(left, 100'000'000)));
      }
    };
    const auto period_ns = static_cast<std::int64_t>(1e9 / seq.info().fps);
    std::int64_t due = vvs::monotonic_ns() + static_cast<std::int64_t>(start_delay_s * 1e9);
    cv::Mat left, right;
    std::uint64_t published = 0;
    do {
      for (int k = first; k < last && !vvs::stop_requested(); ++k) {
        if (k == pause_at) due += static_cast<std::int64_t>(pause_ms) * 1'000'000;
        seq.images(k, left, right);
        sleep_until(due);
        const std::int64_t now = vvs::wall_time_ns();
        writer.publish(left.data, right.data, left.step, now, now);
        ++published;
        due += period_ns;
      }
    } while (loop && !vvs::stop_requested());
    std::printf("vvs-shm-play: published=%llu\n", static_cast<unsigned long long>(published));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vvs-shm-play: %s\n", e.what());
    return 1;
  }
  return 0;
}
