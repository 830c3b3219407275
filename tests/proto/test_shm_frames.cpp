// Shared-memory stereo frames: round trip, missed-frame counting, the seqlock under a
// writer in another process (never a torn frame), writer closed / killed / restarted,
// and refusal of foreign and truncated objects. Timeouts here are hang guards only.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "proto/shm_frames.hpp"

namespace vvs::proto {
namespace {

namespace L = shm_layout;
using Reason = ShmOpenError::Reason;
using Status = ShmReadStatus;

constexpr int kHangGuardMs = 10'000;

// Unique per process and call: several developers' test runs share /dev/shm.
std::string unique_name(const std::string& tag) {
  static int counter = 0;
  return "/vvs-frames-test-" + std::to_string(::getpid()) + "-" + tag + "-" +
         std::to_string(counter++);
}

// Unlinks at the end of a test whatever a failed or killed writer left behind.
struct NameGuard {
  std::string name;
  explicit NameGuard(const std::string& tag) : name(unique_name(tag)) {}
  ~NameGuard() { ::shm_unlink(name.c_str()); }
};

// A fork()ed child that is killed and reaped if the test returns early (a failed
// ASSERT), so that no writer process outlives the test.
struct ChildGuard {
  pid_t pid = -1;
  ~ChildGuard() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
  int wait() {
    int status = 0;
    ::waitpid(pid, &status, 0);
    pid = -1;
    return status;
  }
};

// A pipe whose ends are closed on scope exit; after fork each side closes the end it
// does not use, so a child that dies early gives the parent EOF rather than a hang.
struct Pipe {
  int fd[2] = {-1, -1};
  Pipe() { EXPECT_EQ(::pipe(fd), 0); }
  ~Pipe() {
    for (int& f : fd) close_end(f);
  }
  static void close_end(int& f) {
    if (f >= 0) ::close(f);
    f = -1;
  }
  int& read_end() { return fd[0]; }
  int& write_end() { return fd[1]; }
};

std::int64_t wall_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

struct Image {
  int width, height;
  std::size_t stride;
  std::vector<std::uint8_t> px;
  Image(int w, int h, std::size_t s) : width(w), height(h), stride(s), px(s * std::size_t(h)) {}
  void fill(std::uint8_t v) { std::memset(px.data(), v, px.size()); }
};

// Every pixel (not the padding) of an image equals v. memcmp against a reference row:
// the cross-process test checks every frame it reads and should keep up with the writer.
bool all_equal(const std::uint8_t* p, int w, int h, std::size_t stride, std::uint8_t v) {
  static std::vector<std::uint8_t> ref;
  ref.assign(std::size_t(w), v);
  for (int r = 0; r < h; ++r) {
    if (std::memcmp(p + std::size_t(r) * stride, ref.data(), ref.size()) != 0) return false;
  }
  return true;
}

// The per-frame pattern of the cross-process test: one index decides everything.
std::uint8_t left_value(std::uint64_t index) {
  return std::uint8_t(index % 251);
}
std::uint8_t right_value(std::uint64_t index) {
  return std::uint8_t(index % 251 + 1);
}
std::int64_t left_time(std::uint64_t index) {
  return 1'000'000'000 + std::int64_t(index) * 1000;
}
std::int64_t right_time(std::uint64_t index) {
  return left_time(index) + 7;
}

std::uint64_t publish_pattern(ShmFrameWriter& w, Image& l, Image& r, std::uint64_t index) {
  l.fill(left_value(index));
  r.fill(right_value(index));
  return w.publish(l.px.data(), r.px.data(), l.stride, left_time(index), right_time(index));
}

// Expects open() to throw ShmOpenError with `reason` and `text` in the message.
void expect_refused(const std::string& name, Reason reason, const std::string& text) {
  try {
    ShmFrameReader::open(name);
    ADD_FAILURE() << "opened " << name << " (expected: " << text << ")";
  } catch (const ShmOpenError& e) {
    EXPECT_EQ(e.reason(), reason) << e.what();
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
}

// A raw object with the given bytes (zero-extended to `size`), as a foreign or broken
// writer might leave it.
void make_raw_object(const std::string& name, const std::vector<std::uint8_t>& bytes,
                     std::size_t size) {
  const int fd = ::shm_open(name.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0600);
  ASSERT_GE(fd, 0) << std::strerror(errno);
  ASSERT_EQ(::ftruncate(fd, off_t(size)), 0);
  if (size > 0) {
    void* p = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    ASSERT_NE(p, MAP_FAILED);
    if (!bytes.empty()) std::memcpy(p, bytes.data(), std::min(bytes.size(), size));
    ::munmap(p, size);
  }
  ::close(fd);
}

std::vector<std::uint8_t> read_header_page(const std::string& name) {
  std::vector<std::uint8_t> page(L::kDataOffset);
  const int fd = ::shm_open(name.c_str(), O_RDONLY, 0);
  EXPECT_GE(fd, 0);
  void* p = ::mmap(nullptr, page.size(), PROT_READ, MAP_SHARED, fd, 0);
  EXPECT_NE(p, MAP_FAILED);
  std::memcpy(page.data(), p, page.size());
  ::munmap(p, page.size());
  ::close(fd);
  return page;
}

template <class T>
void patch(std::vector<std::uint8_t>& page, std::size_t offset, T value) {
  std::memcpy(page.data() + offset, &value, sizeof value);
}

TEST(ShmFrames, NamesAreNormalisedAndChecked) {
  EXPECT_EQ(normalize_shm_name("vvs-frames-cam"), "/vvs-frames-cam");
  EXPECT_EQ(normalize_shm_name("/vvs-frames-cam_1.2"), "/vvs-frames-cam_1.2");
  for (const char* bad : {"", "/", "//x", "/a/b", "a/b", "/.", "..", "sp ace", "n\xc3\xa9"}) {
    EXPECT_THROW(normalize_shm_name(bad), std::invalid_argument) << bad;
  }
  EXPECT_NO_THROW(normalize_shm_name(std::string(kShmMaxNameLength, 'a')));
  EXPECT_THROW(normalize_shm_name(std::string(kShmMaxNameLength + 1, 'a')), std::invalid_argument);
  try {
    normalize_shm_name("/a/b");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/a/b"), std::string::npos) << e.what();
  }
  // The writer adds the '/' itself; the reader finds it under either spelling.
  NameGuard n("name");
  auto w = ShmFrameWriter::create(n.name.substr(1), 8, 2, 2);
  EXPECT_EQ(w.name(), n.name);
  EXPECT_EQ(ShmFrameReader::open(n.name.substr(1)).session_id(), w.session_id());
}

TEST(ShmFrames, CreateRefusesOutOfRangeArguments) {
  NameGuard n("range");
  EXPECT_THROW(ShmFrameWriter::create(n.name, 0, 480, 4), std::invalid_argument);
  EXPECT_THROW(ShmFrameWriter::create(n.name, 640, -1, 4), std::invalid_argument);
  EXPECT_THROW(ShmFrameWriter::create(n.name, kShmMaxSide + 1, 480, 4), std::invalid_argument);
  EXPECT_THROW(ShmFrameWriter::create(n.name, 640, 480, 1), std::invalid_argument);
  EXPECT_THROW(ShmFrameWriter::create(n.name, 640, 480, kShmMaxSlots + 1), std::invalid_argument);
  EXPECT_THROW(ShmFrameWriter::create(n.name, 640, 480, 4, 0400), std::invalid_argument);
  EXPECT_THROW(ShmFrameWriter::create(n.name, 640, 480, 4, 01600), std::invalid_argument);
  try {
    ShmFrameWriter::create(n.name, 640, 480, 99);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("slots 99"), std::string::npos) << e.what();
  }
  // Nothing was created by the refused calls.
  expect_refused(n.name, Reason::not_found, "not found");
  EXPECT_THROW(ShmFrameReader::open(n.name, {.stale_timeout_ms = 0}), std::invalid_argument);
}

TEST(ShmFrames, RoundTripsPixelsAndTimestamps) {
  NameGuard n("roundtrip");
  // An odd width and a padded caller stride: rows are not multiples of 8 bytes.
  const int width = 37, height = 5;
  auto w = ShmFrameWriter::create(n.name, width, height, 3, 0640);
  auto r = ShmFrameReader::open(n.name);
  EXPECT_EQ(r.width(), width);
  EXPECT_EQ(r.height(), height);
  EXPECT_EQ(r.slots(), 3);
  EXPECT_EQ(r.stride(), 64u);
  EXPECT_EQ(r.session_id(), w.session_id());
  EXPECT_EQ(r.writer_pid(), ::getpid());
  struct stat st {};
  const int fd = ::shm_open(n.name.c_str(), O_RDONLY, 0);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::fstat(fd, &st), 0);
  ::close(fd);
  EXPECT_EQ(st.st_mode & 0777, 0640u);  // exactly as asked, whatever the umask

  Image left(width, height, 45), right(width, height, 45);
  ShmFrame f;
  // More frames than slots, so every slot is reused; each read right after its publish.
  for (std::uint64_t k = 0; k < 8; ++k) {
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < 45; ++x) {
        left.px[std::size_t(y) * 45 + std::size_t(x)] = std::uint8_t(x * 7 + y * 13 + int(k));
        right.px[std::size_t(y) * 45 + std::size_t(x)] = std::uint8_t(255 - x - y * 3 - int(k));
      }
    }
    const std::int64_t before = wall_ns();
    EXPECT_EQ(w.publish(left.px.data(), right.px.data(), 45, 1000 + std::int64_t(k), -5), k);
    const std::int64_t after = wall_ns();
    ASSERT_EQ(r.wait_next(kHangGuardMs, f), Status::frame);
    EXPECT_EQ(f.index, k);
    EXPECT_EQ(f.missed, 0u);
    EXPECT_EQ(f.capture_ns[0], 1000 + std::int64_t(k));
    EXPECT_EQ(f.capture_ns[1], -5);
    EXPECT_GE(f.publish_wall_ns, before);
    EXPECT_LE(f.publish_wall_ns, after);
    ASSERT_EQ(f.width, width);
    ASSERT_EQ(f.height, height);
    ASSERT_EQ(f.stride, r.stride());
    for (int y = 0; y < height; ++y) {
      for (std::size_t x = 0; x < f.stride; ++x) {
        const std::size_t i = std::size_t(y) * f.stride + x;
        const std::uint8_t want_l = x < std::size_t(width) ? left.px[std::size_t(y) * 45 + x] : 0;
        const std::uint8_t want_r = x < std::size_t(width) ? right.px[std::size_t(y) * 45 + x] : 0;
        ASSERT_EQ(f.left()[i], want_l) << "frame " << k << " row " << y << " col " << x;
        ASSERT_EQ(f.right()[i], want_r) << "frame " << k << " row " << y << " col " << x;
      }
    }
    EXPECT_EQ(r.wait_next(0, f), Status::timeout);  // nothing newer
  }
  EXPECT_EQ(w.published(), 8u);
}

TEST(ShmFrames, NoFrameYetTimesOut) {
  NameGuard n("empty");
  auto w = ShmFrameWriter::create(n.name, 16, 16, 2);
  auto r = ShmFrameReader::open(n.name);
  ShmFrame f;
  EXPECT_EQ(r.wait_next(0, f), Status::timeout);
  EXPECT_EQ(r.wait_next(20, f), Status::timeout);
  EXPECT_EQ(r.wait_next(-3, f), Status::timeout);
}

TEST(ShmFrames, ASlowReaderCountsMissedFramesAndGetsTheNewest) {
  NameGuard n("slow");
  auto w = ShmFrameWriter::create(n.name, 64, 48, 4);
  auto r = ShmFrameReader::open(n.name);
  Image left(64, 48, 64), right(64, 48, 64);
  ShmFrame f;
  // Published before the reader's first look: it gets the newest, nothing counted missed
  // (frames before a reader's first frame were never its to miss).
  for (std::uint64_t k = 0; k < 3; ++k) publish_pattern(w, left, right, k);
  ASSERT_EQ(r.wait_next(0, f), Status::frame);
  EXPECT_EQ(f.index, 2u);
  EXPECT_EQ(f.missed, 0u);
  // Ten more while the reader is busy: more than the ring holds.
  for (std::uint64_t k = 3; k < 13; ++k) publish_pattern(w, left, right, k);
  ASSERT_EQ(r.wait_next(0, f), Status::frame);
  EXPECT_EQ(f.index, 12u);
  EXPECT_EQ(f.missed, 9u);
  EXPECT_TRUE(all_equal(f.left(), f.width, f.height, f.stride, left_value(12)));
  EXPECT_TRUE(all_equal(f.right(), f.width, f.height, f.stride, right_value(12)));
  EXPECT_EQ(f.capture_ns[0], left_time(12));
  EXPECT_EQ(f.capture_ns[1], right_time(12));
  EXPECT_EQ(r.wait_next(0, f), Status::timeout);
  publish_pattern(w, left, right, 13);
  ASSERT_EQ(r.wait_next(0, f), Status::frame);
  EXPECT_EQ(f.index, 13u);
  EXPECT_EQ(f.missed, 0u);
  // A second reader has its own count.
  auto r2 = ShmFrameReader::open(n.name);
  ShmFrame f2;
  ASSERT_EQ(r2.wait_next(0, f2), Status::frame);
  EXPECT_EQ(f2.index, 13u);
  EXPECT_EQ(f2.missed, 0u);
}

TEST(ShmFrames, PreparedBuffersAreReusedFrameAfterFrame) {
  NameGuard n("reuse");
  auto w = ShmFrameWriter::create(n.name, 640, 480, 4);
  auto r = ShmFrameReader::open(n.name);
  ShmFrame f;
  r.prepare(f);
  const std::uint8_t* data = f.pixels.data();
  const std::size_t capacity = f.pixels.capacity();
  Image left(640, 480, 640), right(640, 480, 640);
  for (std::uint64_t k = 0; k < 10; ++k) {
    publish_pattern(w, left, right, k);
    ASSERT_EQ(r.wait_next(kHangGuardMs, f), Status::frame);
    EXPECT_EQ(f.pixels.data(), data);
    EXPECT_EQ(f.pixels.capacity(), capacity);
  }
}

TEST(ShmFrames, PublishRefusesCallerBugs) {
  NameGuard n("bugs");
  auto w = ShmFrameWriter::create(n.name, 32, 4, 2);
  std::vector<std::uint8_t> img(32 * 4);
  EXPECT_THROW(w.publish(img.data(), img.data(), 31, 0, 0), std::invalid_argument);
  EXPECT_THROW(w.publish(nullptr, img.data(), 32, 0, 0), std::invalid_argument);
  EXPECT_THROW(w.publish(img.data(), nullptr, 32, 0, 0), std::invalid_argument);
  EXPECT_EQ(w.published(), 0u);
  EXPECT_EQ(w.publish(img.data(), img.data(), 32, 0, 0), 0u);
}

TEST(ShmFrames, APublishWakesASleepingReader) {
  NameGuard n("wake");
  auto w = ShmFrameWriter::create(n.name, 32, 32, 2);
  // A long stale timeout: were the wake-up lost, this test would take a minute (visible
  // in its duration) rather than fail, since timeouts are not asserted.
  auto r = ShmFrameReader::open(n.name, {.stale_timeout_ms = 60'000});
  std::atomic<int> status{-1};
  std::thread reader([&] {
    ShmFrame f;
    status = int(r.wait_next(60'000, f));
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  Image left(32, 32, 32), right(32, 32, 32);
  publish_pattern(w, left, right, 0);
  reader.join();
  EXPECT_EQ(status.load(), int(Status::frame));
}

// The cross-process test's pattern: in frame k, every pixel of left row r is
// (k + r) mod 251 and of right row r is (k + r + 1) mod 251. One buffer whose row j holds
// j mod 251 serves every frame (frame k's left image starts at row k mod 251, its right
// one a row later), so the writer spends its whole time writing shared memory rather
// than filling images: that makes it overtake the reader's copy as often as possible.
struct RollingPattern {
  int width, height;
  std::vector<std::uint8_t> rows;
  RollingPattern(int w, int h) : width(w), height(h), rows(std::size_t(w) * std::size_t(h + 252)) {
    for (int j = 0; j < h + 252; ++j) {
      std::memset(rows.data() + std::size_t(j) * std::size_t(w), j % 251, std::size_t(w));
    }
  }
  const std::uint8_t* row(std::uint64_t j) const { return rows.data() + j * std::size_t(width); }
  const std::uint8_t* left(std::uint64_t k) const { return row(k % 251); }
  const std::uint8_t* right(std::uint64_t k) const { return row(k % 251 + 1); }
  // Both images and both timestamps agree with frame f.index.
  bool whole(const ShmFrame& f) const {
    const std::uint64_t k = f.index;
    for (int r = 0; r < height; ++r) {
      const std::size_t at = std::size_t(r) * f.stride;
      if (std::memcmp(f.left() + at, left(k + std::uint64_t(r)), std::size_t(width)) != 0 ||
          std::memcmp(f.right() + at, right(k + std::uint64_t(r)), std::size_t(width)) != 0) {
        return false;
      }
    }
    return f.capture_ns[0] == left_time(k) && f.capture_ns[1] == right_time(k);
  }
};

// Stands in for preemption at any point of a copy or a publish: SIGALRM every
// `period_us`, its handler sleeping 20-80 us (varying; plus the timer slack), long
// enough for the other process to publish or copy a whole frame meanwhile, even when
// both share one core (a loaded machine). Without SA_RESTART, so the reader's
// FUTEX_WAIT sees EINTR too. Timers are not inherited by fork()ed children.
class Stalls {
 public:
  explicit Stalls(long period_us) {
    struct sigaction sa {};
    sa.sa_handler = &Stalls::stall;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGALRM, &sa, &old_);
    itimerval t{};
    t.it_interval.tv_usec = period_us;
    t.it_value.tv_usec = period_us;
    ::setitimer(ITIMER_REAL, &t, nullptr);
  }
  ~Stalls() {
    itimerval off{};
    ::setitimer(ITIMER_REAL, &off, nullptr);
    ::sigaction(SIGALRM, &old_, nullptr);
  }
  Stalls(const Stalls&) = delete;
  Stalls& operator=(const Stalls&) = delete;

 private:
  static void stall(int) {  // nanosleep is async-signal-safe
    static std::atomic<unsigned> count{0};
    const unsigned n = count.fetch_add(1, std::memory_order_relaxed);
    const timespec t{0, 20'000 + long(n * 37 % 61) * 1000};
    ::nanosleep(&t, nullptr);
  }
  struct sigaction old_ {};
};

// The key test: a writer in another process publishes as fast as it can into a ring of
// only two slots (so it laps the reader all the time) while this process reads. Every
// frame read must be whole: both images and both timestamps agree with one frame index.
// Checked by breaking the seqlock on purpose (reader without the re-check; writer
// without the odd mark): either gets torn frames reported here within one run, even
// on two cores.
TEST(ShmFrames, FramesFromAWriterProcessAreNeverTorn) {
  NameGuard n("torn");
  const int width = 640, height = 480;
  const std::uint64_t frames = 3000;
  const RollingPattern pattern(width, height);
  Pipe ready, go;
  ChildGuard child{::fork()};
  ASSERT_GE(child.pid, 0);
  if (child.pid == 0) {
    int rc = 0;
    try {
      Pipe::close_end(ready.read_end());
      Pipe::close_end(go.write_end());
      auto w = ShmFrameWriter::create(n.name, width, height, 2);
      char c = 'r';
      if (::write(ready.write_end(), &c, 1) != 1 || ::read(go.read_end(), &c, 1) != 1) {
        ::_exit(3);
      }
      const Stalls stalls(300);
      for (std::uint64_t k = 0; k < frames; ++k) {
        w.publish(pattern.left(k), pattern.right(k), std::size_t(width), left_time(k),
                  right_time(k));
      }
    } catch (...) {
      rc = 2;
    }
    ::_exit(rc);  // the writer's destructor has run: closed, unlinked
  }
  Pipe::close_end(ready.write_end());
  Pipe::close_end(go.read_end());
  char c = 0;
  ASSERT_EQ(::read(ready.read_end(), &c, 1), 1);
  auto r = ShmFrameReader::open(n.name, {.stale_timeout_ms = 5000});
  ASSERT_EQ(::write(go.write_end(), &c, 1), 1);

  ShmFrame f;
  r.prepare(f);
  std::uint64_t received = 0, missed = 0, bad = 0, first = 0, last = 0;
  Status s;
  std::optional<Stalls> stalls(std::in_place, 230);
  // Mostly polling, so that copies start at any moment of the writer's cycle (a reader
  // woken by each publish would start right after it, a whole publish ahead of the
  // writer); after every 64th frame one wait sleeps in FUTEX_WAIT, woken across
  // processes. Polls give up after the hang guard without a frame.
  auto last_frame_at = std::chrono::steady_clock::now();
  for (;;) {
    const bool sleep = received % 64 == 63;
    s = r.wait_next(sleep ? kHangGuardMs : 0, f);
    if (s == Status::timeout && !sleep &&
        std::chrono::steady_clock::now() - last_frame_at <
            std::chrono::milliseconds(kHangGuardMs)) {
      continue;
    }
    if (s != Status::frame) break;
    last_frame_at = std::chrono::steady_clock::now();
    if (received == 0) first = f.index;
    if (received > 0) {
      EXPECT_GT(f.index, last);
      EXPECT_EQ(f.missed, f.index - last - 1);
    }
    if (!pattern.whole(f) && bad++ < 5) ADD_FAILURE() << "torn frame " << f.index;
    last = f.index;
    missed += f.missed;
    ++received;
  }
  stalls.reset();
  EXPECT_EQ(s, Status::writer_closed) << to_string(s);
  const int status = child.wait();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  EXPECT_EQ(bad, 0u);
  EXPECT_GT(received, 0u);
  EXPECT_EQ(last, frames - 1);  // the last frame before close is always delivered
  EXPECT_EQ(first + received + missed, frames);
  std::cout << "read " << received << " of " << frames << " frames, " << missed << " missed, "
            << r.torn_retries() << " copies overtaken by the writer and retried\n";
  RecordProperty("received", int(received));
  RecordProperty("torn_retries", int(r.torn_retries()));
}

TEST(ShmFrames, AClosedWriterIsReportedAfterItsLastFrame) {
  NameGuard n("closed");
  ShmFrame f;
  std::optional<ShmFrameReader> r;
  {
    auto w = ShmFrameWriter::create(n.name, 64, 8, 2);
    r = ShmFrameReader::open(n.name);
    Image left(64, 8, 64), right(64, 8, 64);
    publish_pattern(w, left, right, 0);
    ASSERT_EQ(r->wait_next(0, f), Status::frame);
    publish_pattern(w, left, right, 1);
  }
  // The name is gone, the mapping is not: the frame published before closing still
  // comes, then the close.
  expect_refused(n.name, Reason::not_found, "not found");
  ASSERT_EQ(r->wait_next(kHangGuardMs, f), Status::frame);
  EXPECT_EQ(f.index, 1u);
  EXPECT_TRUE(all_equal(f.left(), 64, 8, f.stride, left_value(1)));
  EXPECT_EQ(r->wait_next(kHangGuardMs, f), Status::writer_closed);
  EXPECT_EQ(r->wait_next(0, f), Status::writer_closed);
}

TEST(ShmFrames, AKilledWriterIsReportedStaleThenItsReplacementClosesIt) {
  NameGuard n("killed");
  Pipe ready;
  ChildGuard child{::fork()};
  ASSERT_GE(child.pid, 0);
  if (child.pid == 0) {  // a camera at 200 Hz until killed
    try {
      Pipe::close_end(ready.read_end());
      auto w = ShmFrameWriter::create(n.name, 32, 32, 4);
      Image left(32, 32, 32), right(32, 32, 32);
      publish_pattern(w, left, right, 0);
      char c = 'r';
      if (::write(ready.write_end(), &c, 1) != 1) ::_exit(3);
      for (std::uint64_t k = 1;; ++k) {
        publish_pattern(w, left, right, k);
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    } catch (...) {
      ::_exit(2);
    }
  }
  Pipe::close_end(ready.write_end());
  char c = 0;
  ASSERT_EQ(::read(ready.read_end(), &c, 1), 1);
  auto r = ShmFrameReader::open(n.name, {.stale_timeout_ms = 200});
  ShmFrame f;
  for (int i = 0; i < 3; ++i) ASSERT_EQ(r.wait_next(kHangGuardMs, f), Status::frame);
  ASSERT_EQ(::kill(child.pid, SIGKILL), 0);
  const int status = child.wait();
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  // At most one frame published between the last read and the kill, then silence.
  Status s = r.wait_next(kHangGuardMs, f);
  if (s == Status::frame) s = r.wait_next(kHangGuardMs, f);
  EXPECT_EQ(s, Status::writer_stale) << to_string(s);
  EXPECT_EQ(r.wait_next(0, f), Status::writer_stale);  // at once, no second wait
  // The dead writer's object is still there; a new writer takes the name over and the
  // old object's readers are told to reopen.
  const std::uint64_t old_session = r.session_id();
  auto w2 = ShmFrameWriter::create(n.name, 32, 32, 4);
  EXPECT_EQ(r.wait_next(0, f), Status::writer_closed);
  r = ShmFrameReader::open(n.name);
  EXPECT_NE(r.session_id(), old_session);
  EXPECT_EQ(r.session_id(), w2.session_id());
}

TEST(ShmFrames, AWriterRestartIsDetected) {
  NameGuard n("restart");
  Image left(16, 4, 16), right(16, 4, 16);
  ShmFrame f;
  // Orderly: the old writer closes, a new one starts under the same name.
  auto w1 = std::make_optional(ShmFrameWriter::create(n.name, 16, 4, 2));
  auto r = ShmFrameReader::open(n.name);
  publish_pattern(*w1, left, right, 0);
  ASSERT_EQ(r.wait_next(0, f), Status::frame);
  const std::uint64_t s1 = w1->session_id();
  w1.reset();
  auto w2 = ShmFrameWriter::create(n.name, 16, 4, 2);
  EXPECT_NE(w2.session_id(), s1);
  EXPECT_EQ(r.wait_next(kHangGuardMs, f), Status::writer_closed);
  r = ShmFrameReader::open(n.name);
  EXPECT_EQ(r.session_id(), w2.session_id());
  publish_pattern(w2, left, right, 0);
  ASSERT_EQ(r.wait_next(0, f), Status::frame);
  EXPECT_EQ(f.index, 0u);  // a new session counts from 0 again
  EXPECT_EQ(f.missed, 0u);

  // Take-over while the old writer still runs (a restart that did not wait for the
  // old process): its readers are told at once, even with frames still coming.
  auto w3 = ShmFrameWriter::create(n.name, 16, 4, 2);
  EXPECT_TRUE(w2.replaced());
  EXPECT_FALSE(w3.replaced());
  publish_pattern(w2, left, right, 1);
  EXPECT_EQ(r.wait_next(0, f), Status::writer_closed);
  // The replaced writer's end must not unlink the new writer's object.
  { [[maybe_unused]] auto gone = std::move(w2); }
  r = ShmFrameReader::open(n.name);
  EXPECT_EQ(r.session_id(), w3.session_id());
}

TEST(ShmFrames, ForeignAndBrokenObjectsAreRefusedWithAClearError) {
  NameGuard n("foreign");
  expect_refused(n.name, Reason::not_found, "not found");

  make_raw_object(n.name, {}, 0);  // a writer between shm_open and ftruncate
  expect_refused(n.name, Reason::not_ready, "size 0");
  make_raw_object(n.name, std::vector<std::uint8_t>(100, 0xab), 100);
  expect_refused(n.name, Reason::incompatible, "smaller than a frame header");
  make_raw_object(n.name, std::vector<std::uint8_t>(8192, 0xab), 8192);
  expect_refused(n.name, Reason::incompatible, "not a frame object");
  make_raw_object(n.name, {}, 1 << 20);  // header not written yet
  expect_refused(n.name, Reason::not_ready, "no header yet");

  // Broken copies of a real header.
  std::vector<std::uint8_t> page;
  std::size_t total = 0;
  {
    NameGuard real("real");
    auto w = ShmFrameWriter::create(real.name, 640, 480, 4);
    page = read_header_page(real.name);
    std::memcpy(&total, page.data() + offsetof(L::ShmFramesHeader, total_bytes), sizeof total);
  }
  make_raw_object(n.name, page, total);
  EXPECT_NO_THROW(ShmFrameReader::open(n.name));  // the copy itself is fine

  auto broken = page;
  patch(broken, offsetof(L::ShmFramesHeader, version), std::uint32_t{99});
  make_raw_object(n.name, broken, total);
  expect_refused(n.name, Reason::incompatible, "layout version 99");

  make_raw_object(n.name, page, total - L::kPlaneAlign);
  expect_refused(n.name, Reason::incompatible, "truncated");
  make_raw_object(n.name, page, L::kDataOffset);
  expect_refused(n.name, Reason::incompatible, "truncated");

  broken = page;
  patch(broken, offsetof(L::ShmFramesHeader, width), std::uint32_t{641});
  make_raw_object(n.name, broken, total);
  expect_refused(n.name, Reason::incompatible, "inconsistent header");

  broken = page;
  patch(broken, offsetof(L::ShmFramesHeader, slots), std::uint32_t{1000});
  make_raw_object(n.name, broken, total);
  expect_refused(n.name, Reason::incompatible, "out of range");

  broken = page;
  patch(broken, offsetof(L::ShmFramesHeader, cameras), std::uint32_t{3});
  make_raw_object(n.name, broken, total);
  expect_refused(n.name, Reason::incompatible, "cameras 3");

  // A writer replaces a foreign object of its name rather than failing.
  make_raw_object(n.name, std::vector<std::uint8_t>(8192, 0xab), 8192);
  auto w = ShmFrameWriter::create(n.name, 8, 8, 2);
  EXPECT_EQ(ShmFrameReader::open(n.name).session_id(), w.session_id());
}

TEST(ShmFrames, MovedObjectsKeepWorking) {
  NameGuard n("move");
  auto w = ShmFrameWriter::create(n.name, 8, 8, 2);
  ShmFrameWriter w2 = std::move(w);
  auto r = ShmFrameReader::open(n.name);
  ShmFrameReader r2 = std::move(r);
  Image left(8, 8, 8), right(8, 8, 8);
  publish_pattern(w2, left, right, 0);
  ShmFrame f;
  EXPECT_EQ(r2.wait_next(0, f), Status::frame);
  EXPECT_EQ(r.wait_next(0, f), Status::writer_closed);  // NOLINT: moved-from is defined
  EXPECT_THROW(w.publish(left.px.data(), right.px.data(), 8, 0, 0), std::invalid_argument);
}

}  // namespace
}  // namespace vvs::proto
