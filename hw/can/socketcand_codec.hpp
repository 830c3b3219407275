#pragma once
// The socketcand ASCII protocol's raw mode, as both our client and fakecan-hub
// speak it (linux-can/socketcand's documented protocol):
//   server greeting   < hi >
//   open a bus        < open can0 >          -> < ok > | < error ... >
//   raw mode          < rawmode >            -> < ok >
//   send a frame      < send 123 3 11 22 33 > (id hex, length, bytes hex)
//   receive a frame   < frame 123 1680000000.123456 112233 > (id, s.us, data)
//   echo              < echo >               -> < echo >
// Ids are hex; extended ids have 8 hex digits (socketcand's convention).
// Parsing is strict: a malformed command is reported, never guessed.

#include <optional>
#include <string>
#include <string_view>

#include "hw/can/can_frame.hpp"

namespace vvs::can {

// Splits a byte stream into "< ... >" messages: feed() bytes, then next() until empty.
class SocketcandFramer {
 public:
  void feed(std::string_view bytes) { buffer_.append(bytes); }
  // The next complete message without its angle brackets and outer spaces.
  // Garbage outside brackets is dropped (and counted).
  std::optional<std::string> next();
  std::size_t dropped_bytes() const { return dropped_; }
  // A peer that never closes a bracket cannot grow the buffer without bound.
  static constexpr std::size_t kMaxMessage = 512;

 private:
  std::string buffer_;
  std::size_t dropped_ = 0;
};

// Blocking read of the next message from socket `fd` (not real-time: set-up and
// tests): waits up to timeout_ms. nullopt on time-out or when the peer closed
// (`closed` says which).
std::optional<std::string> read_message(int fd, SocketcandFramer& framer, int timeout_ms,
                                        bool* closed = nullptr);

std::string format_send(const CanFrame& f);   // "< send ... >"
std::string format_frame(const CanFrame& f);  // "< frame ... >"

// Parses the body of "send" / "frame" messages ("send 123 3 11 22 33").
// Returns an error text, or nullopt on success with `out` filled.
std::optional<std::string> parse_send(std::string_view body, CanFrame& out);
std::optional<std::string> parse_frame(std::string_view body, CanFrame& out);

}  // namespace vvs::can
