#pragma once
// The socketcand ASCII protocol's raw mode, as both our client and fakecan-hub
// speak it (linux-can/socketcand's documented protocol and daemon):
//   server greeting   < hi >
//   open a bus        < open can0 >          -> < ok > | < error ... >
//   raw mode          < rawmode >            -> < ok >
//   send a frame      < send 123 3 11 22 33 >          (id hex, length, bytes hex)
//   send RTR          < sendrtr 123 4 >                (id hex, DLC)
//   send CAN FD       < fdsend 123 01 12 11 22 ... >   (id, flags hex, length, bytes)
//   receive a frame   < frame 123 1680000000.123456 112233 >  (id, s.us, data)
//   receive RTR       < rtr 123 1680000000.123456 4 >
//   receive CAN FD    < fdframe 123 01 1680000000.123456 1122... >  (id, flags, s.us, data)
//   error frame       < error 004 1680000000.123456 0010000000000000 > (class, s.us, data)
//   echo              < echo >               -> < echo >
// Ids are hex; extended ids have 8 hex digits (socketcand's convention); an id
// may carry the Linux can_id flags (RTR, error). The socketcand daemon sends an
// error frame's class and time only; fakecan-hub adds the 8 data bytes (the
// controller state is in data[1]); both forms are read, and so is a "frame"
// whose id carries the error flag. Parsing is strict: a malformed message is
// reported, never guessed.
//
// Real-time safe (no allocation, no exceptions): SocketcandFramer, the
// buffer-based format_*() and the decode_*() functions. The std::string
// wrappers are for set-up, the hub and tests; they call the same code.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "hw/can/can_frame.hpp"

namespace vvs::can {

// Splits a byte stream into "< ... >" messages in a fixed buffer. Either read
// straight into prepare() and commit(n), or feed() bytes; then next() until
// empty before reading more (next() leaves at most kMaxMessage bytes behind).
class SocketcandFramer {
 public:
  // A peer that never closes a bracket cannot grow the buffer without bound.
  static constexpr std::size_t kMaxMessage = 512;
  static constexpr std::size_t kCapacity = 4096;

  // Free room at the end of the buffer (compacts first).
  std::span<char> prepare() noexcept;
  void commit(std::size_t n) noexcept { end_ += n <= kCapacity - end_ ? n : kCapacity - end_; }
  // Copies what fits; returns how many bytes were taken.
  std::size_t feed(std::string_view bytes) noexcept;
  // The next complete message without its angle brackets and outer spaces; it
  // stays valid until the next prepare() or feed(). Garbage outside brackets,
  // and a message cut short by a new '<', are dropped (and counted).
  std::optional<std::string_view> next() noexcept;
  std::size_t dropped_bytes() const noexcept { return dropped_; }

 private:
  std::array<char, kCapacity> buf_;
  std::size_t begin_ = 0, end_ = 0;
  std::size_t dropped_ = 0;
};

// Blocking read of the next message from socket `fd` (not real-time: set-up and
// tests): waits up to timeout_ms. nullopt on time-out or when the peer closed
// (`closed` says which).
std::optional<std::string> read_message(int fd, SocketcandFramer& framer, int timeout_ms,
                                        bool* closed = nullptr);

// Why a message did not parse. `token` points into the parsed text.
enum class CodecErrc : std::uint8_t {
  none,
  syntax,           // wrong command or number of fields
  bad_id,           // token
  id_range,         // standard id above 0x7FF
  bad_length,       // token, max
  length_mismatch,  // expected, got
  bad_byte,         // token
  bad_flags,        // token
  bad_timestamp,    // token
  bad_data,         // token
  error_flag,       // a sender may not send error frames
};
struct CodecError {
  CodecErrc code = CodecErrc::none;
  std::string_view token;
  std::uint32_t expected = 0, got = 0;
  bool ok() const noexcept { return code == CodecErrc::none; }
};
std::string describe(const CodecError& e);  // the text the hub answers with

// The longest message format_*() writes (an extended CAN FD frame with 64 bytes).
inline constexpr std::size_t kMaxFormatted = 256;

// "< send ... >", "< sendrtr ... >" or "< fdsend ... >" into out[0, cap): the
// number of characters written, 0 if the frame cannot be sent (see sendable())
// or cap is too small. No terminating NUL.
std::size_t format_send(const CanFrame& f, char* out, std::size_t cap) noexcept;
// "< frame ... >", "< rtr ... >", "< fdframe ... >" or "< error ... >" (with data).
std::size_t format_frame(const CanFrame& f, char* out, std::size_t cap) noexcept;
std::string format_send(const CanFrame& f);
std::string format_frame(const CanFrame& f);

// A client's message to a raw-mode server: "send ...", "sendrtr ..." or "fdsend ...".
CodecError decode_send(std::string_view body, CanFrame& out) noexcept;
// A raw-mode server's frame message: "frame", "rtr", "fdframe" or an error frame.
CodecError decode_frame(std::string_view body, CanFrame& out) noexcept;

// What a raw-mode client does with a server message.
enum class Incoming : std::uint8_t {
  frame,      // `out` holds a frame (data, RTR, FD or error frame)
  reply,      // "ok", "echo", "error <text>" and the like: not a frame
  malformed,  // looked like a frame but did not parse
};
Incoming classify_incoming(std::string_view body, CanFrame& out) noexcept;

// As decode_*(), for callers that want the text: an error text, or nullopt on
// success with `out` filled.
std::optional<std::string> parse_send(std::string_view body, CanFrame& out);
std::optional<std::string> parse_frame(std::string_view body, CanFrame& out);

}  // namespace vvs::can
