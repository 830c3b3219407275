// Shared-memory stereo frames: the seqlock ring, its header checks and the futex wake-up.
// Why the design is what it is: shm_frames.hpp.
#include "proto/shm_frames.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <system_error>
#include <utility>

#include <fcntl.h>
#include <linux/futex.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include "common/clock.hpp"

namespace vvs::proto {

namespace L = shm_layout;

namespace {

// Shared words must be lock-free atomics to be usable between processes at all
// (a lock-based atomic would keep its lock in this process), and lock-free atomics are
// address-free, so two mappings at different addresses work on the same word.
static_assert(std::atomic_ref<std::uint64_t>::is_always_lock_free);
static_assert(std::atomic_ref<std::int64_t>::is_always_lock_free);
static_assert(std::atomic_ref<std::uint32_t>::is_always_lock_free);
static_assert(std::atomic_ref<std::uint64_t>::required_alignment == alignof(std::uint64_t));
static_assert(std::atomic_ref<std::uint32_t>::required_alignment == alignof(std::uint32_t));
static_assert(offsetof(L::ShmFramesHeader, published) % 64 == 0);
static_assert(offsetof(L::ShmFramesHeader, wake) % alignof(std::uint32_t) == 0);
static_assert(L::kSlotMetaOffset + kShmMaxSlots * sizeof(L::ShmSlotMeta) <= L::kDataOffset);
static_assert(L::kRowAlign % sizeof(std::uint64_t) == 0);

// Readers map the object read-only, and std::atomic_ref<const T> is C++26, so loads go
// through a non-const atomic_ref. On the targets (x86-64, AArch64) an 8- or 4-byte
// atomic load is one load instruction, never a read-modify-write, so it is fine on a
// read-only page; readers never call anything but load() on shared words.
template <class T>
std::atomic_ref<T> shared(const T& word) {
  return std::atomic_ref<T>(const_cast<T&>(word));
}

constexpr std::size_t round_up(std::size_t v, std::size_t a) {
  return (v + a - 1) / a * a;
}

struct Geometry {
  std::size_t stride, plane_bytes, total_bytes;
};
// Width, height and slots already range-checked, so nothing here can overflow
// (at most 8192 * 8192 * 2 * 16 bytes, 2 GiB).
Geometry geometry(int width, int height, int slots) {
  Geometry g{};
  g.stride = round_up(static_cast<std::size_t>(width), L::kRowAlign);
  g.plane_bytes = round_up(g.stride * static_cast<std::size_t>(height), L::kPlaneAlign);
  g.total_bytes = L::kDataOffset + static_cast<std::size_t>(slots) * L::kCameras * g.plane_bytes;
  return g;
}

std::system_error os_error(const std::string& what, const std::string& name, int err = errno) {
  return std::system_error(err, std::generic_category(),
                           "shared-memory frames '" + name + "': " + what);
}

// Not FUTEX_PRIVATE_FLAG: the word is shared between processes.
void futex_wake_all(const std::uint32_t* word) noexcept {
  ::syscall(SYS_futex, const_cast<std::uint32_t*>(word), FUTEX_WAKE, INT_MAX, nullptr, nullptr, 0);
}
// Sleeps while *word == expected, at most timeout_ns; returns on a wake, a change of the
// word, a signal or the timeout alike (the caller re-checks everything).
void futex_wait(const std::uint32_t* word, std::uint32_t expected, std::int64_t timeout_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(timeout_ns % 1'000'000'000);
  ::syscall(SYS_futex, const_cast<std::uint32_t*>(word), FUTEX_WAIT, expected, &ts, nullptr, 0);
}

L::ShmFramesHeader& header_of(std::uint8_t* base) {
  return *reinterpret_cast<L::ShmFramesHeader*>(base);
}
const L::ShmFramesHeader& header_of(const std::uint8_t* base) {
  return *reinterpret_cast<const L::ShmFramesHeader*>(base);
}
const L::ShmSlotMeta& slot_meta(const std::uint8_t* base, std::size_t slot) {
  return reinterpret_cast<const L::ShmSlotMeta*>(base + L::kSlotMetaOffset)[slot];
}
L::ShmSlotMeta& slot_meta(std::uint8_t* base, std::size_t slot) {
  return reinterpret_cast<L::ShmSlotMeta*>(base + L::kSlotMetaOffset)[slot];
}

// Copies n bytes of one caller row (any alignment) into a shared row (8-aligned, with
// room up to the next multiple of 8) as relaxed atomic words. Allocation-free.
void store_row(std::uint8_t* dst, const std::uint8_t* src, std::size_t n) noexcept {
  auto* d = reinterpret_cast<std::uint64_t*>(dst);
  const std::size_t words = n / 8, tail = n % 8;
  for (std::size_t i = 0; i < words; ++i) {
    std::uint64_t w;
    std::memcpy(&w, src + 8 * i, 8);
    std::atomic_ref<std::uint64_t>(d[i]).store(w, std::memory_order_relaxed);
  }
  if (tail != 0) {
    std::uint64_t w = 0;  // the row's padding stays zero
    std::memcpy(&w, src + 8 * words, tail);
    std::atomic_ref<std::uint64_t>(d[words]).store(w, std::memory_order_relaxed);
  }
}

// Copies `bytes` (a multiple of 8) of shared memory into a private buffer with relaxed
// atomic loads. Allocation-free.
void load_words(std::uint8_t* dst, const std::uint8_t* src, std::size_t bytes) noexcept {
  const auto* s = reinterpret_cast<const std::uint64_t*>(src);
  const std::size_t words = bytes / 8;
  for (std::size_t i = 0; i < words; ++i) {
    const std::uint64_t w = shared(s[i]).load(std::memory_order_relaxed);
    std::memcpy(dst + 8 * i, &w, 8);
  }
}

bool name_char_ok(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
         c == '_' || c == '-';
}

void check_range(const char* what, int v, int lo, int hi) {
  if (v < lo || v > hi) {
    throw std::invalid_argument(std::string("shared-memory frames: ") + what + " " +
                                std::to_string(v) + " is out of range [" + std::to_string(lo) +
                                ", " + std::to_string(hi) + "]");
  }
}

// A new writer takes the name over: readers of the old object learn it at once (closed
// = replaced, woken) rather than after a stale timeout. An object that is not ours (or
// too small to hold a header) is just unlinked.
void take_over(const std::string& name) {
  const int fd = ::shm_open(name.c_str(), O_RDWR, 0);
  if (fd < 0) {
    if (errno == ENOENT) return;
    throw os_error("cannot open the existing object to replace it", name);
  }
  struct stat st {};
  if (::fstat(fd, &st) == 0 && static_cast<std::size_t>(st.st_size) >= L::kDataOffset) {
    void* p = ::mmap(nullptr, L::kDataOffset, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    if (p != MAP_FAILED) {
      auto& h = header_of(static_cast<std::uint8_t*>(p));
      if (std::atomic_ref<std::uint64_t>(h.magic).load(std::memory_order_acquire) == L::kMagic) {
        std::atomic_ref<std::uint32_t>(h.closed).store(L::kReplaced, std::memory_order_release);
        std::atomic_ref<std::uint32_t>(h.wake).fetch_add(1, std::memory_order_release);
        futex_wake_all(&h.wake);
      }
      ::munmap(p, L::kDataOffset);
    }
  }
  ::close(fd);
  if (::shm_unlink(name.c_str()) != 0 && errno != ENOENT) {
    throw os_error("cannot unlink the existing object to replace it", name);
  }
}

std::uint64_t new_session_id() {
  std::random_device rd;
  std::uint64_t id = (std::uint64_t{rd()} << 32) ^ std::uint64_t{rd()} ^
                     static_cast<std::uint64_t>(clock_ns(CLOCK_MONOTONIC));
  return id == 0 ? 1 : id;
}

}  // namespace

std::string normalize_shm_name(std::string_view name) {
  std::string_view bare = name;
  if (!bare.empty() && bare.front() == '/') bare.remove_prefix(1);
  const auto bad = [&](const std::string& why) {
    return std::invalid_argument("shared-memory frames: name '" + std::string(name) +
                                 "' is invalid: " + why);
  };
  if (bare.empty()) throw bad("it is empty");
  if (bare.size() > kShmMaxNameLength) {
    throw bad("longer than " + std::to_string(kShmMaxNameLength) + " characters");
  }
  if (bare == "." || bare == "..") throw bad("'.' and '..' are not names");
  for (const char c : bare) {
    if (c == '/') throw bad("only one '/', at the start, is allowed");
    if (!name_char_ok(c)) throw bad("allowed characters are A-Z a-z 0-9 . _ -");
  }
  return "/" + std::string(bare);
}

const char* to_string(ShmReadStatus s) {
  switch (s) {
    case ShmReadStatus::frame:
      return "frame";
    case ShmReadStatus::timeout:
      return "timeout";
    case ShmReadStatus::writer_closed:
      return "writer closed";
    case ShmReadStatus::writer_stale:
      return "writer stale";
  }
  return "?";
}

// ---------------------------------------------------------------------------------------
// Writer

ShmFrameWriter ShmFrameWriter::create(std::string_view name_in, int width, int height, int slots,
                                      unsigned mode) {
  const std::string name = normalize_shm_name(name_in);
  check_range("width", width, 1, kShmMaxSide);
  check_range("height", height, 1, kShmMaxSide);
  check_range("slots", slots, kShmMinSlots, kShmMaxSlots);
  if ((mode & ~0777u) != 0 || (mode & 0600u) != 0600u) {
    throw std::invalid_argument("shared-memory frames '" + name +
                                "': mode must be permission bits including 0600");
  }
  const Geometry g = geometry(width, height, slots);

  take_over(name);
  const int fd = ::shm_open(name.c_str(), O_RDWR | O_CREAT | O_EXCL, static_cast<mode_t>(mode));
  if (fd < 0) throw os_error("shm_open(O_CREAT | O_EXCL)", name);
  // From here a failure must not leave a half-made object behind.
  const auto fail = [&](const std::string& what, int err) {
    ::close(fd);
    ::shm_unlink(name.c_str());
    return os_error(what, name, err);
  };
  if (::fchmod(fd, static_cast<mode_t>(mode)) != 0) throw fail("fchmod", errno);  // not umask's
  if (::ftruncate(fd, static_cast<off_t>(g.total_bytes)) != 0) throw fail("ftruncate", errno);
  if (const int err = ::posix_fallocate(fd, 0, static_cast<off_t>(g.total_bytes)); err != 0) {
    throw fail("posix_fallocate of " + std::to_string(g.total_bytes) + " bytes (/dev/shm full?)",
               err);
  }
  void* p =
      ::mmap(nullptr, g.total_bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_POPULATE, fd, 0);
  if (p == MAP_FAILED) throw fail("mmap", errno);
  ::close(fd);  // the mapping keeps the object

  ShmFrameWriter w;
  w.name_ = name;
  w.base_ = static_cast<std::uint8_t*>(p);
  w.size_ = g.total_bytes;
  w.width_ = width;
  w.height_ = height;
  w.slots_ = slots;
  w.stride_ = g.stride;
  w.plane_bytes_ = g.plane_bytes;
  w.session_id_ = new_session_id();

  // Fresh tmpfs pages are zero: seq 0, published 0, closed kOpen, padding 0.
  auto& h = header_of(w.base_);
  h.version = L::kVersion;
  h.data_offset = static_cast<std::uint32_t>(L::kDataOffset);
  h.width = static_cast<std::uint32_t>(width);
  h.height = static_cast<std::uint32_t>(height);
  h.stride = static_cast<std::uint32_t>(g.stride);
  h.cameras = L::kCameras;
  h.slots = static_cast<std::uint32_t>(slots);
  h.plane_bytes = g.plane_bytes;
  h.total_bytes = g.total_bytes;
  h.session_id = w.session_id_;
  h.created_wall_ns = clock_ns(CLOCK_REALTIME);
  h.writer_pid = static_cast<std::int32_t>(::getpid());
  std::atomic_ref<std::int64_t>(h.heartbeat_ns)
      .store(clock_ns(CLOCK_MONOTONIC), std::memory_order_relaxed);
  // Last: a reader that sees the magic (acquire) sees every field above.
  std::atomic_ref<std::uint64_t>(h.magic).store(L::kMagic, std::memory_order_release);
  return w;
}

ShmFrameWriter::ShmFrameWriter(ShmFrameWriter&& o) noexcept {
  *this = std::move(o);
}

ShmFrameWriter& ShmFrameWriter::operator=(ShmFrameWriter&& o) noexcept {
  if (this != &o) {
    release();
    name_ = std::move(o.name_);
    base_ = std::exchange(o.base_, nullptr);
    size_ = std::exchange(o.size_, 0);
    width_ = o.width_;
    height_ = o.height_;
    slots_ = o.slots_;
    stride_ = o.stride_;
    plane_bytes_ = o.plane_bytes_;
    session_id_ = o.session_id_;
    next_index_ = o.next_index_;
  }
  return *this;
}

ShmFrameWriter::~ShmFrameWriter() {
  release();
}

void ShmFrameWriter::release() noexcept {
  if (base_ == nullptr) return;
  auto& h = header_of(base_);
  // Closed by us only if no new writer flagged this object replaced; a replacing writer
  // has unlinked the name already and may own a new object under it by now.
  std::uint32_t expected = L::kOpen;
  const bool ours = std::atomic_ref<std::uint32_t>(h.closed).compare_exchange_strong(
      expected, L::kClosedByWriter, std::memory_order_release, std::memory_order_relaxed);
  std::atomic_ref<std::uint32_t>(h.wake).fetch_add(1, std::memory_order_release);
  futex_wake_all(&h.wake);
  if (ours) {
    // The name may still have been taken over between the flag and here (two writers
    // starting and stopping within microseconds): check it still names this object.
    const std::uint64_t session = h.session_id;
    const int fd = ::shm_open(name_.c_str(), O_RDONLY, 0);
    if (fd >= 0) {
      struct stat st {};
      bool same = false;
      if (::fstat(fd, &st) == 0 && static_cast<std::size_t>(st.st_size) >= L::kDataOffset) {
        void* p = ::mmap(nullptr, L::kDataOffset, PROT_READ, MAP_SHARED, fd, 0);
        if (p != MAP_FAILED) {
          same = header_of(static_cast<const std::uint8_t*>(p)).session_id == session;
          ::munmap(p, L::kDataOffset);
        }
      }
      ::close(fd);
      if (same) ::shm_unlink(name_.c_str());
    }
  }
  ::munmap(base_, size_);
  base_ = nullptr;
}

std::uint64_t ShmFrameWriter::publish(const std::uint8_t* left, const std::uint8_t* right,
                                      std::size_t stride, std::int64_t left_time_ns,
                                      std::int64_t right_time_ns) {
  const auto w = static_cast<std::size_t>(width_);
  if (base_ == nullptr)
    throw std::invalid_argument("ShmFrameWriter::publish on a moved-from writer");
  if (left == nullptr || right == nullptr || stride < w) {
    throw std::invalid_argument("ShmFrameWriter::publish('" + name_ + "'): null image or stride " +
                                std::to_string(stride) + " < width " + std::to_string(width_));
  }
  const std::uint64_t index = next_index_;
  const auto slot = static_cast<std::size_t>(index % static_cast<std::uint64_t>(slots_));
  auto& meta = slot_meta(base_, slot);
  std::atomic_ref<std::uint64_t> seq(meta.seq);
  const std::uint64_t s = seq.load(std::memory_order_relaxed);  // only this writer writes it

  // Seqlock write: odd, then (after a release fence, so no data store is seen before the
  // odd value by a reader that fences after its loads) the data, then even (release).
  seq.store(s + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  std::atomic_ref<std::uint64_t>(meta.frame_index).store(index, std::memory_order_relaxed);
  std::atomic_ref<std::int64_t>(meta.capture_ns[0]).store(left_time_ns, std::memory_order_relaxed);
  std::atomic_ref<std::int64_t>(meta.capture_ns[1]).store(right_time_ns, std::memory_order_relaxed);
  std::atomic_ref<std::int64_t>(meta.publish_wall_ns)
      .store(clock_ns(CLOCK_REALTIME), std::memory_order_relaxed);
  const std::uint8_t* images[2] = {left, right};
  for (std::size_t cam = 0; cam < L::kCameras; ++cam) {
    std::uint8_t* plane = base_ + L::kDataOffset + (slot * L::kCameras + cam) * plane_bytes_;
    for (std::size_t r = 0; r < static_cast<std::size_t>(height_); ++r) {
      store_row(plane + r * stride_, images[cam] + r * stride, w);
    }
  }
  seq.store(s + 2, std::memory_order_release);

  auto& h = header_of(base_);
  std::atomic_ref<std::uint64_t>(h.published).store(index + 1, std::memory_order_release);
  std::atomic_ref<std::int64_t>(h.heartbeat_ns)
      .store(clock_ns(CLOCK_MONOTONIC), std::memory_order_relaxed);
  std::atomic_ref<std::uint32_t>(h.wake).fetch_add(1, std::memory_order_release);
  futex_wake_all(&h.wake);
  next_index_ = index + 1;
  return index;
}

void ShmFrameWriter::heartbeat() noexcept {
  if (base_ == nullptr) return;
  std::atomic_ref<std::int64_t>(header_of(base_).heartbeat_ns)
      .store(clock_ns(CLOCK_MONOTONIC), std::memory_order_relaxed);
}

bool ShmFrameWriter::replaced() const noexcept {
  return base_ != nullptr &&
         shared(header_of(base_).closed).load(std::memory_order_acquire) == L::kReplaced;
}

// ---------------------------------------------------------------------------------------
// Reader

ShmFrameReader ShmFrameReader::open(std::string_view name_in, Options options) {
  const std::string name = normalize_shm_name(name_in);
  if (options.stale_timeout_ms < 1) {
    throw std::invalid_argument("shared-memory frames '" + name + "': stale_timeout_ms " +
                                std::to_string(options.stale_timeout_ms) + " must be >= 1");
  }
  const std::string who = "shared-memory frames '" + name + "'";
  using R = ShmOpenError::Reason;

  const int fd = ::shm_open(name.c_str(), O_RDONLY, 0);
  if (fd < 0) {
    if (errno == ENOENT) {
      throw ShmOpenError(R::not_found, who + " not found (is its writer running?)");
    }
    throw os_error("shm_open(O_RDONLY)", name);
  }
  struct Fd {
    int fd;
    ~Fd() { ::close(fd); }
  } guard{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw os_error("fstat", name);
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size == 0) {
    throw ShmOpenError(R::not_ready, who + " has size 0: its writer is still creating it");
  }
  if (size < L::kDataOffset) {
    throw ShmOpenError(R::incompatible, who + " is " + std::to_string(size) +
                                            " bytes, smaller than a frame header (" +
                                            std::to_string(L::kDataOffset) + "): not ours");
  }

  // The header page first: nothing else is mapped until it has been checked.
  L::ShmFramesHeader h{};
  {
    void* p = ::mmap(nullptr, L::kDataOffset, PROT_READ, MAP_SHARED, fd, 0);
    if (p == MAP_FAILED) throw os_error("mmap of the header", name);
    const auto& sh = header_of(static_cast<const std::uint8_t*>(p));
    const std::uint64_t magic = shared(sh.magic).load(std::memory_order_acquire);
    // The constant fields, written before the magic; a private copy from here on.
    std::memcpy(static_cast<void*>(&h), &sh, offsetof(L::ShmFramesHeader, pad0));
    ::munmap(p, L::kDataOffset);
    h.magic = magic;
  }
  const auto bad = [&](const std::string& why) {
    return ShmOpenError(R::incompatible, who + ": " + why);
  };
  if (h.magic == 0) {
    throw ShmOpenError(R::not_ready,
                       who +
                           " has no header yet: its writer is still creating it (or the "
                           "object is not a frame object)");
  }
  if (h.magic != L::kMagic) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "magic 0x%016llx, expected 0x%016llx",
                  static_cast<unsigned long long>(h.magic),
                  static_cast<unsigned long long>(L::kMagic));
    throw bad(std::string("not a frame object (") + buf + ")");
  }
  if (h.version != L::kVersion) {
    throw bad("layout version " + std::to_string(h.version) + ", this reader reads version " +
              std::to_string(L::kVersion) + " (rebuild writer and reader from one source)");
  }
  const auto in = [](std::uint32_t v, int lo, int hi) {
    return v >= static_cast<std::uint32_t>(lo) && v <= static_cast<std::uint32_t>(hi);
  };
  if (h.data_offset != L::kDataOffset || h.cameras != L::kCameras || !in(h.width, 1, kShmMaxSide) ||
      !in(h.height, 1, kShmMaxSide) || !in(h.slots, kShmMinSlots, kShmMaxSlots)) {
    throw bad("header out of range (data offset " + std::to_string(h.data_offset) + ", cameras " +
              std::to_string(h.cameras) + ", " + std::to_string(h.width) + "x" +
              std::to_string(h.height) + ", " + std::to_string(h.slots) +
              " slots; allowed: 4096, 2, 1..8192 x 1..8192, 2..16 slots)");
  }
  const int width = static_cast<int>(h.width), height = static_cast<int>(h.height);
  const int slots = static_cast<int>(h.slots);
  const Geometry g = geometry(width, height, slots);
  if (h.stride != g.stride || h.plane_bytes != g.plane_bytes || h.total_bytes != g.total_bytes) {
    throw bad("inconsistent header (stride " + std::to_string(h.stride) + ", plane " +
              std::to_string(h.plane_bytes) + ", total " + std::to_string(h.total_bytes) +
              " bytes; " + std::to_string(width) + "x" + std::to_string(height) + " with " +
              std::to_string(slots) + " slots needs " + std::to_string(g.stride) + ", " +
              std::to_string(g.plane_bytes) + ", " + std::to_string(g.total_bytes) + ")");
  }
  if (size != g.total_bytes) {
    throw bad("is " + std::to_string(size) + " bytes but its header (" + std::to_string(width) +
              "x" + std::to_string(height) + ", " + std::to_string(slots) + " slots) needs " +
              std::to_string(g.total_bytes) + ": truncated or not ours");
  }

  void* p = ::mmap(nullptr, size, PROT_READ, MAP_SHARED | MAP_POPULATE, fd, 0);
  if (p == MAP_FAILED) throw os_error("mmap", name);
  ShmFrameReader r;
  r.name_ = name;
  r.base_ = static_cast<const std::uint8_t*>(p);
  r.size_ = size;
  r.width_ = width;
  r.height_ = height;
  r.slots_ = slots;
  r.stride_ = g.stride;
  r.plane_bytes_ = g.plane_bytes;
  r.session_id_ = h.session_id;
  r.writer_pid_ = h.writer_pid;
  r.stale_timeout_ns_ = std::int64_t{options.stale_timeout_ms} * 1'000'000;
  return r;
}

ShmFrameReader::ShmFrameReader(ShmFrameReader&& o) noexcept {
  *this = std::move(o);
}

ShmFrameReader& ShmFrameReader::operator=(ShmFrameReader&& o) noexcept {
  if (this != &o) {
    release();
    name_ = std::move(o.name_);
    base_ = std::exchange(o.base_, nullptr);
    size_ = std::exchange(o.size_, 0);
    width_ = o.width_;
    height_ = o.height_;
    slots_ = o.slots_;
    stride_ = o.stride_;
    plane_bytes_ = o.plane_bytes_;
    session_id_ = o.session_id_;
    writer_pid_ = o.writer_pid_;
    stale_timeout_ns_ = o.stale_timeout_ns_;
    have_last_ = o.have_last_;
    last_index_ = o.last_index_;
    torn_retries_ = o.torn_retries_;
  }
  return *this;
}

ShmFrameReader::~ShmFrameReader() {
  release();
}

void ShmFrameReader::release() noexcept {
  if (base_ == nullptr) return;
  ::munmap(const_cast<std::uint8_t*>(base_), size_);
  base_ = nullptr;
}

void ShmFrameReader::prepare(ShmFrame& f) const {
  f.width = width_;
  f.height = height_;
  f.stride = stride_;
  f.pixels.resize(L::kCameras * stride_ * static_cast<std::size_t>(height_));
}

bool ShmFrameReader::try_copy_newest(ShmFrame& out) {
  const auto& h = header_of(base_);
  const std::size_t plane_copy = stride_ * static_cast<std::size_t>(height_);
  // A few attempts: each failure means the writer overtook this copy, and the retry
  // takes the newer frame. If the writer keeps winning, wait_next() waits for the next
  // publish (the futex word has moved, so that returns at once) and tries again.
  for (int attempt = 0; attempt < 4; ++attempt) {
    const std::uint64_t count = shared(h.published).load(std::memory_order_acquire);
    if (count == 0) return false;
    const std::uint64_t newest = count - 1;
    if (have_last_ && newest <= last_index_) return false;
    const auto slot = static_cast<std::size_t>(newest % static_cast<std::uint64_t>(slots_));
    const auto& meta = slot_meta(base_, slot);

    // Seqlock read: even (acquire), the data (relaxed), an acquire fence, the same value.
    const std::uint64_t s0 = shared(meta.seq).load(std::memory_order_acquire);
    if ((s0 & 1) != 0) {  // the writer lapped the ring and is rewriting this slot
      ++torn_retries_;
      continue;
    }
    const std::uint64_t index = shared(meta.frame_index).load(std::memory_order_relaxed);
    const std::int64_t t0 = shared(meta.capture_ns[0]).load(std::memory_order_relaxed);
    const std::int64_t t1 = shared(meta.capture_ns[1]).load(std::memory_order_relaxed);
    const std::int64_t tp = shared(meta.publish_wall_ns).load(std::memory_order_relaxed);
    for (std::size_t cam = 0; cam < L::kCameras; ++cam) {
      load_words(out.pixels.data() + cam * plane_copy,
                 base_ + L::kDataOffset + (slot * L::kCameras + cam) * plane_bytes_, plane_copy);
    }
    std::atomic_thread_fence(std::memory_order_acquire);
    const std::uint64_t s1 = shared(meta.seq).load(std::memory_order_relaxed);
    // The slot holds `newest` or, if the writer lapped before s0, a newer frame of the
    // same slot: both are whole frames. Anything else breaks the protocol: skip it.
    if (s1 != s0 || index < newest ||
        index % static_cast<std::uint64_t>(slots_) != static_cast<std::uint64_t>(slot)) {
      ++torn_retries_;
      continue;
    }
    out.index = index;
    out.missed = have_last_ ? index - last_index_ - 1 : 0;
    out.capture_ns[0] = t0;
    out.capture_ns[1] = t1;
    out.publish_wall_ns = tp;
    have_last_ = true;
    last_index_ = index;
    return true;
  }
  return false;
}

ShmReadStatus ShmFrameReader::wait_next(int timeout_ms, ShmFrame& out) {
  if (base_ == nullptr) return ShmReadStatus::writer_closed;
  if (out.width != width_ || out.height != height_ || out.stride != stride_ ||
      out.pixels.size() != L::kCameras * stride_ * static_cast<std::size_t>(height_)) {
    prepare(out);  // the only allocation, on a fresh or foreign ShmFrame
  }
  const auto& h = header_of(base_);
  const std::int64_t deadline =
      clock_ns(CLOCK_MONOTONIC) + std::int64_t{std::max(timeout_ms, 0)} * 1'000'000;
  for (;;) {
    const std::uint32_t closed = shared(h.closed).load(std::memory_order_acquire);
    if (closed == L::kReplaced) return ShmReadStatus::writer_closed;
    // Read the futex word before looking for a frame: a publish after this load changes
    // it, so the FUTEX_WAIT below returns at once instead of missing that frame.
    const std::uint32_t wake = shared(h.wake).load(std::memory_order_acquire);
    if (try_copy_newest(out)) return ShmReadStatus::frame;
    // Closed was read before the copy: every frame published before closing was seen.
    if (closed != L::kOpen) return ShmReadStatus::writer_closed;

    const std::int64_t now = clock_ns(CLOCK_MONOTONIC);
    const std::int64_t beat = shared(h.heartbeat_ns).load(std::memory_order_relaxed);
    if (now - beat > stale_timeout_ns_) return ShmReadStatus::writer_stale;
    if (now >= deadline) return ShmReadStatus::timeout;
    // Wake up in time to call the writer stale if it stays silent.
    const std::int64_t until_stale = beat + stale_timeout_ns_ - now + 1'000'000;
    futex_wait(&h.wake, wake, std::min(deadline - now, until_stale));
  }
}

}  // namespace vvs::proto
