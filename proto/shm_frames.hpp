#pragma once
// Stereo frames in POSIX shared memory: one writer (cell-sim's simulated cameras, or a
// capture process) hands timestamped 8-bit grey pairs to any number of readers (the
// vision server) on the same machine. Standard library and POSIX only (no OpenCV), so
// the writer can be embedded anywhere; a reader wraps the pixels in a cv::Mat itself:
//   cv::Mat left(f.height, f.width, CV_8UC1, f.left(), f.stride);
//
// Why this design:
// - A ring of `slots` stereo slots, each guarded by its own seqlock (odd while being
//   written). The writer never waits for anyone: a slow reader misses frames and is
//   told how many (frame indices are consecutive), a reader that copies while the
//   writer laps the ring sees the sequence change and retries with the newer frame.
//   With a ring the writer is normally writing a different slot from the one being
//   copied, so retries are rare; the seqlock is what makes them safe when they happen.
// - Every shared word (sequence, indices, timestamps, and the pixels too) is read and
//   written through std::atomic_ref, relaxed, inside acquire/release fences as the
//   seqlock needs (Boehm, "Can seqlocks get along with programming language memory
//   models?", 2012). Plain memcpy of the pixels would be the usual data race that
//   "works"; 8-byte relaxed atomics compile to plain moves and are well defined, at
//   2.4x a memcpy's time (24 against 10 us for a 640x480 pair, docs/benchmarks.md).
//   Pixel rows in shared memory are padded to 64 bytes and every camera plane starts on
//   a page, so word copies are aligned and a GPU consumer could register a plane.
// - Readers map the object read-only: nothing a reader does (or a crashed or buggy one
//   leaves behind) can corrupt frames or stall the writer. The price is that the writer
//   cannot know whether anyone sleeps, so each publish ends with one FUTEX_WAKE syscall
//   on a 32-bit word in the header (about 1.3 us, 5 % of a 640x480 publish, as
//   measured in docs/benchmarks.md). Readers sleep on that word (FUTEX_WAIT, not private:
//   it is shared between processes) rather than polling, so a new frame wakes them at
//   once.
// - "No new frame yet" and "the writer is gone" are told apart by a closed flag (set by
//   the writer's destructor, or by a new writer that takes the name over) and a
//   heartbeat (CLOCK_MONOTONIC, written at each publish and by heartbeat()); a writer
//   killed without running its destructor shows up as a stale heartbeat. CLOCK_MONOTONIC
//   is shared by all processes of one machine (outside separate time namespaces).
// - A header checked field by field against the object's size: a truncated, foreign or
//   other-version object is refused at open with a message saying what is wrong, and
//   after open the reader addresses memory only from its own validated copy of the
//   geometry, never from shared fields that another process could change.
//
// Writer restart: create() flags an existing object of the same name "replaced" (its
// readers get writer_closed at once, instead of waiting for a stale heartbeat) and
// unlinks it before making a fresh one with a new session id. The reader's answer to
// writer_closed is to open the name again; after writer_stale, to retry opening now and
// then (it finds the same dead object, session_id() unchanged, until a new writer
// replaces it; a reader still on the dead object then gets writer_closed). Two live
// writers on one name is a configuration error that is not detected: the second one
// simply takes the name.
//
// Unlinking: the writer's destructor (or a replacing writer) unlinks the name, but a
// reader's mapping stays valid until the reader is destroyed (POSIX keeps the memory
// until the last munmap): its last frame can still be read, it never faults. Shrinking
// the object under a reader (ftruncate by a third process) would fault it; only the
// owner of the object (mode 0600 by default) can do that.
//
// Threads: one writer object is used by one thread, one reader object by one thread;
// any number of reader objects (in any processes) may share one name.

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace vvs::proto {

// ---------------------------------------------------------------------------------------
// The shared-memory layout (a protocol between processes, so it is spelled out here).
// Byte order and alignment are the machine's own: both sides run on one machine.
//   [0, 4096)        ShmFramesHeader, then ShmSlotMeta[slots] at offset 256
//   [4096, total)    pixel planes: plane (slot s, camera c) at
//                    4096 + (2 s + c) * plane_bytes, plane_bytes = stride * height
//                    rounded up to 4096; row r of a plane at r * stride.
// The first 16 bytes (magic, version, data offset) stay the same in every version, so
// any reader can tell "another version" from "not ours".
namespace shm_layout {

inline constexpr std::uint64_t kMagic = 0x454d415246535656ull;  // "VVSFRAME" in a hex dump
inline constexpr std::uint32_t kVersion = 1;
inline constexpr std::uint32_t kCameras = 2;
inline constexpr std::size_t kDataOffset = 4096;  // pixel planes start on a page
inline constexpr std::size_t kSlotMetaOffset = 256;
inline constexpr std::size_t kRowAlign = 64;
inline constexpr std::size_t kPlaneAlign = 4096;

// closed flag values
inline constexpr std::uint32_t kOpen = 0;
inline constexpr std::uint32_t kClosedByWriter = 1;  // orderly end: drain, then closed
inline constexpr std::uint32_t kReplaced = 2;        // a new writer took the name

struct ShmFramesHeader {
  // Written once by the writer before `magic` (release); read by readers after an
  // acquire load of `magic`.
  std::uint64_t magic;
  std::uint32_t version;
  std::uint32_t data_offset;  // kDataOffset
  std::uint32_t width;        // pixels
  std::uint32_t height;
  std::uint32_t stride;  // bytes per row in shared memory, multiple of kRowAlign
  std::uint32_t cameras;
  std::uint32_t slots;
  std::uint32_t reserved0;
  std::uint64_t plane_bytes;
  std::uint64_t total_bytes;  // the object's size
  std::uint64_t session_id;   // random per create(): tells writer restarts apart
  std::int64_t created_wall_ns;
  std::int32_t writer_pid;  // for messages only
  std::uint32_t reserved1;
  std::uint8_t pad0[128 - 80];
  // Writer-updated, atomic (own cache line).
  std::uint64_t published;    // frames published; the newest is published - 1
  std::int64_t heartbeat_ns;  // CLOCK_MONOTONIC of the writer's last sign of life
  std::uint32_t wake;         // futex word: incremented after each publish and at close
  std::uint32_t closed;       // kOpen, kClosedByWriter, kReplaced
  std::uint8_t pad1[256 - 152];
};
static_assert(sizeof(ShmFramesHeader) == kSlotMetaOffset);

struct ShmSlotMeta {
  std::uint64_t seq;  // seqlock: odd while the slot is being written
  std::uint64_t frame_index;
  std::int64_t capture_ns[kCameras];  // CLOCK_REALTIME, per camera
  std::int64_t publish_wall_ns;       // CLOCK_REALTIME when the writer published
  std::uint8_t pad[64 - 40];
};
static_assert(sizeof(ShmSlotMeta) == 64);

}  // namespace shm_layout

// Limits checked by create() and by a reader against the header.
inline constexpr int kShmMaxSide = 8192;
inline constexpr int kShmMinSlots = 2;  // one slot would make every read race the writer
inline constexpr int kShmMaxSlots = 16;
inline constexpr std::size_t kShmMaxNameLength = 200;

// Turns "cams" into "/cams"; throws std::invalid_argument (naming the name and the
// rule) unless it is 1..200 characters of [A-Za-z0-9._-] after the one leading '/'
// and not "." or "..". Allocates (set-up only).
std::string normalize_shm_name(std::string_view name);

// One stereo pair as a reader copied it. Buffers belong to the caller and are reused:
// ShmFrameReader::prepare() sizes them once, then wait_next() allocates nothing.
struct ShmFrame {
  std::uint64_t index = 0;              // the writer's frame index (0, 1, 2, ...)
  std::uint64_t missed = 0;             // frames published since the previous frame this reader
                                        // returned and never returned (0 on the first frame)
  std::int64_t capture_ns[2] = {0, 0};  // left, right: CLOCK_REALTIME capture times
  std::int64_t publish_wall_ns = 0;     // CLOCK_REALTIME when the writer published
  int width = 0;
  int height = 0;
  std::size_t stride = 0;  // bytes per row in `pixels` (>= width, rows padded)
  // Left plane, then right plane, each height * stride bytes.
  std::vector<std::uint8_t> pixels;

  const std::uint8_t* left() const { return pixels.data(); }
  const std::uint8_t* right() const { return pixels.data() + stride * std::size_t(height); }
};

enum class ShmReadStatus {
  frame,          // `out` holds a frame newer than the last one returned
  timeout,        // no new frame within the timeout; the writer is alive
  writer_closed,  // the writer ended (or was replaced by a new one): open the name again
  writer_stale,   // no sign of life from the writer for the stale timeout (killed?)
};
const char* to_string(ShmReadStatus s);

// What made ShmFrameReader::open() refuse (other OS failures throw std::system_error).
class ShmOpenError : public std::runtime_error {
 public:
  enum class Reason {
    not_found,     // no object of that name: the writer is not running
    not_ready,     // the writer is still creating it: retry shortly
    incompatible,  // foreign, truncated, other version or inconsistent: do not retry
  };
  ShmOpenError(Reason reason, const std::string& message)
      : std::runtime_error(message), reason_(reason) {}
  Reason reason() const { return reason_; }

 private:
  Reason reason_;
};

class ShmFrameWriter {
 public:
  // Creates the object `name` (normalised as above) for width x height 8-bit pairs in
  // a ring of `slots`, with permissions `mode` (0640 lets a group read). An existing
  // object of that name is flagged replaced and unlinked first. The memory is reserved
  // now (posix_fallocate), so a full /dev/shm fails here, not as SIGBUS at publish.
  // Throws std::invalid_argument for out-of-range arguments and std::system_error
  // naming the object for OS failures. Allocates; set-up only.
  static ShmFrameWriter create(std::string_view name, int width, int height, int slots = 4,
                               unsigned mode = 0600);

  ShmFrameWriter(ShmFrameWriter&& other) noexcept;
  ShmFrameWriter& operator=(ShmFrameWriter&& other) noexcept;
  ShmFrameWriter(const ShmFrameWriter&) = delete;
  ShmFrameWriter& operator=(const ShmFrameWriter&) = delete;
  // Sets the closed flag, wakes readers, unlinks the name (unless a newer writer has
  // replaced this one) and unmaps. Readers keep a valid mapping.
  ~ShmFrameWriter();

  // Copies one stereo pair (width x height bytes each, rows `stride` bytes apart in the
  // caller's buffers) into the next slot and returns its frame index (0, 1, ...).
  // Never waits for readers. Allocates nothing, takes no lock; makes one FUTEX_WAKE
  // syscall. Throws std::invalid_argument only on a caller bug (null image, stride <
  // width), before touching shared memory.
  std::uint64_t publish(const std::uint8_t* left, const std::uint8_t* right, std::size_t stride,
                        std::int64_t left_time_ns, std::int64_t right_time_ns);

  // A sign of life without a frame, for a writer that pauses longer than readers' stale
  // timeout (also between create() and a slow first frame). Real-time safe (one clock
  // read, one store).
  void heartbeat() noexcept;

  const std::string& name() const { return name_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int slots() const { return slots_; }
  std::size_t stride() const { return stride_; }  // of the shared rows
  std::uint64_t session_id() const { return session_id_; }
  std::uint64_t published() const { return next_index_; }
  // True once a newer writer took the name over (publishing goes on, unseen by readers
  // that reopened).
  bool replaced() const noexcept;

 private:
  ShmFrameWriter() = default;
  void release() noexcept;

  std::string name_;
  std::uint8_t* base_ = nullptr;
  std::size_t size_ = 0;
  int width_ = 0, height_ = 0, slots_ = 0;
  std::size_t stride_ = 0, plane_bytes_ = 0;
  std::uint64_t session_id_ = 0;
  std::uint64_t next_index_ = 0;
};

class ShmFrameReader {
 public:
  struct Options {
    // No frame and no heartbeat for this long: writer_stale. Writers publish at camera
    // rate (10-100 Hz), so a second is many missed frames and no false alarm on a
    // loaded machine.
    int stale_timeout_ms = 1000;
  };

  // Maps the object `name` read-only and checks its header. Throws ShmOpenError (see
  // its reasons; the message names the object and what is wrong), std::invalid_argument
  // for a bad name or option, std::system_error for other OS failures. Set-up only.
  static ShmFrameReader open(std::string_view name, Options options);
  static ShmFrameReader open(std::string_view name) { return open(name, Options{}); }

  ShmFrameReader(ShmFrameReader&& other) noexcept;
  ShmFrameReader& operator=(ShmFrameReader&& other) noexcept;
  ShmFrameReader(const ShmFrameReader&) = delete;
  ShmFrameReader& operator=(const ShmFrameReader&) = delete;
  ~ShmFrameReader();

  // Sizes `frame`'s buffers for this object (allocates; set-up). wait_next() does it
  // itself when they do not fit, i.e. only on its first call.
  void prepare(ShmFrame& frame) const;

  // Copies the newest complete frame newer than the last one returned into `out`,
  // waiting up to timeout_ms (0: just look) for one. A frame published before the
  // writer closed is still returned before writer_closed. No allocation once `out` is
  // prepared, no lock; sleeps in FUTEX_WAIT, never blocks the writer. Not real-time
  // (it may retry a copy the writer overtook), which is fine for the vision server.
  ShmReadStatus wait_next(int timeout_ms, ShmFrame& out);

  const std::string& name() const { return name_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int slots() const { return slots_; }
  std::size_t stride() const { return stride_; }
  std::uint64_t session_id() const { return session_id_; }
  int writer_pid() const { return writer_pid_; }
  // Copies discarded because the writer overwrote the slot meanwhile (diagnostics).
  std::uint64_t torn_retries() const { return torn_retries_; }

 private:
  ShmFrameReader() = default;
  bool try_copy_newest(ShmFrame& out);
  void release() noexcept;

  std::string name_;
  const std::uint8_t* base_ = nullptr;
  std::size_t size_ = 0;
  int width_ = 0, height_ = 0, slots_ = 0;
  std::size_t stride_ = 0, plane_bytes_ = 0;
  std::uint64_t session_id_ = 0;
  int writer_pid_ = 0;
  std::int64_t stale_timeout_ns_ = 0;
  bool have_last_ = false;
  std::uint64_t last_index_ = 0;
  std::uint64_t torn_retries_ = 0;
};

}  // namespace vvs::proto
