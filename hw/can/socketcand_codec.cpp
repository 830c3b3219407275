#include "hw/can/socketcand_codec.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>

#include <poll.h>
#include <sys/socket.h>

#include "hw/can/can_error.hpp"
#include "hw/can/text_writer.hpp"

namespace vvs::can {
namespace {

// The words of a message, split on spaces, in a fixed array (the longest
// message, fdsend with 64 bytes, has 68).
struct Words {
  static constexpr std::size_t kMax = 72;
  std::array<std::string_view, kMax> w;
  std::size_t n = 0;
  bool overflow = false;
  std::string_view operator[](std::size_t i) const noexcept { return w[i]; }
};

Words split(std::string_view s) noexcept {
  Words out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && s[i] == ' ') ++i;
    const std::size_t start = i;
    while (i < s.size() && s[i] != ' ') ++i;
    if (i == start) break;
    if (out.n == Words::kMax) {
      out.overflow = true;
      break;
    }
    out.w[out.n++] = s.substr(start, i - start);
  }
  return out;
}

bool hex(std::string_view s, std::uint32_t& v) noexcept {
  if (s.empty() || s.size() > 8) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, 16);
  return ec == std::errc() && p == s.data() + s.size();
}

bool decimal(std::string_view s, std::uint32_t& v) noexcept {
  if (s.empty() || s.size() > 3) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, 10);
  return ec == std::errc() && p == s.data() + s.size();
}

CodecError fail(CodecErrc c, std::string_view token = {}, std::uint32_t expected = 0,
                std::uint32_t got = 0) noexcept {
  return CodecError{c, token, expected, got};
}

// The id field: up to 3 hex digits standard, 8 extended; the Linux flags may
// ride in it (socketcand passes the id to the kernel as it is).
CodecError parse_id(std::string_view w, CanFrame& f) noexcept {
  std::uint32_t raw = 0;
  if (!hex(w, raw)) return fail(CodecErrc::bad_id, w);
  if (raw & kCanErrFlag) {
    f.error = true;
    f.id = raw & kCanErrMask;
    return {};
  }
  f.remote = (raw & kCanRtrFlag) != 0;
  f.extended = w.size() == 8 || (raw & kCanEffFlag) != 0;
  f.id = raw & (f.extended ? kCanEffMask : kCanSffMask);
  if (!f.extended && (raw & kCanEffMask) > kCanSffMask) return fail(CodecErrc::id_range, w);
  return {};
}

// "sec[.fraction]" with up to 9 fraction digits.
CodecError parse_timestamp(std::string_view w, std::int64_t& ns) noexcept {
  const auto dot = w.find('.');
  const auto sec = w.substr(0, dot);
  std::int64_t s = 0;
  if (sec.empty() || sec.size() > 12) return fail(CodecErrc::bad_timestamp, w);
  if (const auto [p, ec] = std::from_chars(sec.data(), sec.data() + sec.size(), s);
      ec != std::errc() || p != sec.data() + sec.size() || s < 0) {
    return fail(CodecErrc::bad_timestamp, w);
  }
  std::int64_t frac_ns = 0;
  if (dot != std::string_view::npos) {
    const auto frac = w.substr(dot + 1);
    if (frac.empty() || frac.size() > 9) return fail(CodecErrc::bad_timestamp, w);
    for (const char c : frac) {
      if (c < '0' || c > '9') return fail(CodecErrc::bad_timestamp, w);
    }
    std::uint32_t v = 0;
    std::from_chars(frac.data(), frac.data() + frac.size(), v);
    frac_ns = v;
    for (std::size_t i = frac.size(); i < 9; ++i) frac_ns *= 10;
  }
  ns = s * 1'000'000'000 + frac_ns;
  return {};
}

// Data after a frame's time: one word of hex pairs (what the socketcand daemon
// writes) or one word per byte (what its protocol document shows).
CodecError parse_data(const Words& w, std::size_t first, std::size_t max_len,
                      CanFrame& f) noexcept {
  std::size_t n = 0;
  if (w.n == first + 1) {
    const auto d = w[first];
    if (d.size() % 2 != 0 || d.size() > 2 * max_len) return fail(CodecErrc::bad_data, d);
    for (std::size_t i = 0; i < d.size() / 2; ++i) {
      std::uint32_t byte = 0;
      if (!hex(d.substr(2 * i, 2), byte)) return fail(CodecErrc::bad_data, d);
      f.data[n++] = static_cast<std::uint8_t>(byte);
    }
  } else {
    if (w.n - first > max_len) return fail(CodecErrc::bad_data, w[first + max_len]);
    for (std::size_t i = first; i < w.n; ++i) {
      std::uint32_t byte = 0;
      if (w[i].size() != 2 || !hex(w[i], byte)) return fail(CodecErrc::bad_data, w[i]);
      f.data[n++] = static_cast<std::uint8_t>(byte);
    }
  }
  f.length = static_cast<std::uint8_t>(n);
  return {};
}

// "<length> <byte> <byte> ...": one hex byte per word, as many as the length says.
CodecError parse_bytes(const Words& w, std::size_t at, bool fd, CanFrame& f) noexcept {
  std::uint32_t n = 0;
  const std::uint32_t max = fd ? 64 : 8;
  if (!decimal(w[at], n) || n > max || (fd && !valid_fd_length(n))) {
    return fail(CodecErrc::bad_length, w[at], max);
  }
  const std::size_t given = w.n - at - 1;
  if (given != n) return fail(CodecErrc::length_mismatch, {}, n, static_cast<std::uint32_t>(given));
  for (std::uint32_t i = 0; i < n; ++i) {
    std::uint32_t byte = 0;
    const auto b = w[at + 1 + i];
    if (b.size() > 2 || !hex(b, byte)) return fail(CodecErrc::bad_byte, b);
    f.data[i] = static_cast<std::uint8_t>(byte);
  }
  f.length = static_cast<std::uint8_t>(n);
  return {};
}

CodecError parse_fd_flags(std::string_view w, CanFrame& f) noexcept {
  std::uint32_t flags = 0;
  if (w.size() > 2 || !hex(w, flags) || flags > 0x0F) return fail(CodecErrc::bad_flags, w);
  f.fd_flags = static_cast<std::uint8_t>(flags);
  return {};
}

// A frame asking for data carries none: normalise what a sender put there.
void clear_remote_data(CanFrame& f) noexcept {
  if (f.remote) f.data.fill(0);
}

// Bounded writer into a caller's buffer; remembers running out of room.
void put_id(TextWriter& o, const CanFrame& f) noexcept {
  if (f.extended) {
    o.hex(f.id & kCanEffMask, 8);
  } else {
    o.hex(f.id & kCanSffMask, 3);
  }
}

void put_time(TextWriter& o, std::int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  o.dec(static_cast<std::uint64_t>(ns / 1'000'000'000));
  o.put('.');
  o.dec(static_cast<std::uint64_t>((ns % 1'000'000'000) / 1000), 6);
}

constexpr std::string_view kSendUsage = "expected 'send <id> <length> <bytes...>'";
constexpr std::string_view kSendRtrUsage = "expected 'sendrtr <id> <dlc>'";
constexpr std::string_view kFdSendUsage = "expected 'fdsend <id> <flags> <length> <bytes...>'";
constexpr std::string_view kFrameUsage = "expected 'frame <id> <seconds.micros> [data]'";
constexpr std::string_view kRtrUsage = "expected 'rtr <id> <seconds.micros> <dlc>'";
constexpr std::string_view kFdFrameUsage =
    "expected 'fdframe <id> <flags> <seconds.micros> [data]'";
constexpr std::string_view kErrorUsage = "expected 'error <class> <seconds.micros> [data]'";

}  // namespace

std::span<char> SocketcandFramer::prepare() noexcept {
  if (begin_ > 0) {
    std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  return {buf_.data() + end_, kCapacity - end_};
}

std::size_t SocketcandFramer::feed(std::string_view bytes) noexcept {
  const auto room = prepare();
  const std::size_t n = std::min(room.size(), bytes.size());
  std::memcpy(room.data(), bytes.data(), n);
  end_ += n;
  return n;
}

std::optional<std::string_view> SocketcandFramer::next() noexcept {
  for (;;) {
    std::size_t open = begin_;
    while (open < end_ && buf_[open] != '<') ++open;
    dropped_ += open - begin_;
    begin_ = open;
    if (open == end_) {
      begin_ = end_ = 0;
      return std::nullopt;
    }
    std::size_t close = open + 1;
    while (close < end_ && buf_[close] != '>' && buf_[close] != '<') ++close;
    if (close == end_) {
      if (end_ - begin_ > kMaxMessage) {  // never closed: drop it
        dropped_ += end_ - begin_;
        begin_ = end_ = 0;
      }
      return std::nullopt;
    }
    if (buf_[close] == '<') {  // a message cut short: resynchronise on the new one
      dropped_ += close - begin_;
      begin_ = close;
      continue;
    }
    std::string_view body(buf_.data() + open + 1, close - open - 1);
    begin_ = close + 1;
    const auto b = body.find_first_not_of(' ');
    if (b == std::string_view::npos) continue;  // "< >": nothing
    const auto e = body.find_last_not_of(' ');
    return body.substr(b, e - b + 1);
  }
}

std::optional<std::string> read_message(int fd, SocketcandFramer& framer, int timeout_ms,
                                        bool* closed) {
  if (closed != nullptr) *closed = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    if (auto m = framer.next()) return std::string(*m);
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          end - std::chrono::steady_clock::now())
                          .count();
    pollfd p{fd, POLLIN, 0};
    if (left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) return std::nullopt;
    const auto room = framer.prepare();
    const ssize_t n = ::recv(fd, room.data(), room.size(), 0);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
      if (closed != nullptr) *closed = true;
      return std::nullopt;
    }
    if (n > 0) framer.commit(static_cast<std::size_t>(n));
  }
}

std::string describe(const CodecError& e) {
  const std::string tok(e.token);
  switch (e.code) {
    case CodecErrc::none:
      return "ok";
    case CodecErrc::syntax:
      return tok;
    case CodecErrc::bad_id:
      return "bad CAN id '" + tok + "'";
    case CodecErrc::id_range:
      return "standard CAN id above 0x7FF";
    case CodecErrc::bad_length:
      return "bad length '" + tok + "' (" +
             (e.expected > 8 ? "0..8, 12, 16, 20, 24, 32, 48, 64" : "0..8") + ")";
    case CodecErrc::length_mismatch:
      return "length " + std::to_string(e.expected) + " but " + std::to_string(e.got) +
             " data bytes";
    case CodecErrc::bad_byte:
      return "bad data byte '" + tok + "'";
    case CodecErrc::bad_flags:
      return "bad CAN FD flags '" + tok + "' (hex 0..F)";
    case CodecErrc::bad_timestamp:
      return "bad timestamp '" + tok + "'";
    case CodecErrc::bad_data:
      return "bad data '" + tok + "'";
    case CodecErrc::error_flag:
      return "error frames cannot be sent";
  }
  return "unknown codec error";
}

std::size_t format_send(const CanFrame& f, char* out, std::size_t cap) noexcept {
  if (!sendable(f)) return 0;
  TextWriter o(out, cap);
  if (f.fd) {
    o.str("< fdsend ");
    put_id(o, f);
    o.put(' ');
    o.byte(f.fd_flags);
    o.put(' ');
    o.dec(f.length);
    for (std::size_t i = 0; i < f.length; ++i) {
      o.put(' ');
      o.byte(f.data[i]);
    }
  } else if (f.remote && !f.extended) {
    // The only way to ask for a standard-id RTR (fakecan-hub takes it in raw mode).
    o.str("< sendrtr ");
    put_id(o, f);
    o.put(' ');
    o.dec(f.length);
  } else if (f.remote) {
    // Extended RTR as the socketcand daemon passes it on: the flag in the id, and
    // as many (ignored) bytes as the DLC says.
    o.str("< send ");
    o.hex(kCanRtrFlag | (f.id & kCanEffMask), 8);
    o.put(' ');
    o.dec(f.length);
    for (std::size_t i = 0; i < f.length; ++i) o.str(" 00");
  } else {
    o.str("< send ");
    put_id(o, f);
    o.put(' ');
    o.dec(f.length);
    for (std::size_t i = 0; i < f.length; ++i) {
      o.put(' ');
      o.byte(f.data[i]);
    }
  }
  o.str(" >");
  return o.done();
}

std::size_t format_frame(const CanFrame& f, char* out, std::size_t cap) noexcept {
  TextWriter o(out, cap);
  const std::size_t max_len = f.fd ? 64 : 8;
  if (f.length > max_len) return 0;
  if (f.error) {
    o.str("< error ");
    o.hex(f.id & kCanErrMask, 3);
    o.put(' ');
    put_time(o, f.timestamp_ns);
  } else if (f.remote) {
    o.str("< rtr ");
    put_id(o, f);
    o.put(' ');
    put_time(o, f.timestamp_ns);
    o.put(' ');
    o.dec(f.length);
    o.str(" >");
    return o.done();
  } else if (f.fd) {
    o.str("< fdframe ");
    put_id(o, f);
    o.put(' ');
    o.byte(f.fd_flags);
    o.put(' ');
    put_time(o, f.timestamp_ns);
  } else {
    o.str("< frame ");
    put_id(o, f);
    o.put(' ');
    put_time(o, f.timestamp_ns);
  }
  // As the socketcand daemon: the data as one word (none: two spaces).
  o.put(' ');
  for (std::size_t i = 0; i < f.length; ++i) o.byte(f.data[i]);
  o.str(" >");
  return o.done();
}

std::string format_send(const CanFrame& f) {
  char buf[kMaxFormatted];
  return std::string(buf, format_send(f, buf, sizeof buf));
}

std::string format_frame(const CanFrame& f) {
  char buf[kMaxFormatted];
  return std::string(buf, format_frame(f, buf, sizeof buf));
}

CodecError decode_send(std::string_view body, CanFrame& out) noexcept {
  const Words w = split(body);
  CanFrame f;
  const std::string_view cmd = w.n > 0 ? w[0] : std::string_view{};
  if (cmd == "send") {
    if (w.n < 3 || w.overflow) return fail(CodecErrc::syntax, kSendUsage);
    if (auto e = parse_id(w[1], f); !e.ok()) return e;
    if (f.error) return fail(CodecErrc::error_flag);
    if (auto e = parse_bytes(w, 2, false, f); !e.ok()) return e;
  } else if (cmd == "sendrtr") {
    if (w.n != 3) return fail(CodecErrc::syntax, kSendRtrUsage);
    if (auto e = parse_id(w[1], f); !e.ok()) return e;
    if (f.error) return fail(CodecErrc::error_flag);
    std::uint32_t dlc = 0;
    if (!decimal(w[2], dlc) || dlc > 8) return fail(CodecErrc::bad_length, w[2], 8);
    f.remote = true;
    f.length = static_cast<std::uint8_t>(dlc);
  } else if (cmd == "fdsend") {
    if (w.n < 4 || w.overflow) return fail(CodecErrc::syntax, kFdSendUsage);
    if (auto e = parse_id(w[1], f); !e.ok()) return e;
    if (f.error) return fail(CodecErrc::error_flag);
    if (f.remote) return fail(CodecErrc::bad_id, w[1]);  // CAN FD has no RTR
    if (auto e = parse_fd_flags(w[2], f); !e.ok()) return e;
    f.fd = true;
    if (auto e = parse_bytes(w, 3, true, f); !e.ok()) return e;
  } else {
    return fail(CodecErrc::syntax, kSendUsage);
  }
  clear_remote_data(f);
  out = f;
  return {};
}

CodecError decode_frame(std::string_view body, CanFrame& out) noexcept {
  const Words w = split(body);
  CanFrame f;
  const std::string_view cmd = w.n > 0 ? w[0] : std::string_view{};
  if (cmd == "frame") {
    if (w.n < 3 || w.overflow) return fail(CodecErrc::syntax, kFrameUsage);
    if (auto e = parse_id(w[1], f); !e.ok()) return e;
    if (auto e = parse_timestamp(w[2], f.timestamp_ns); !e.ok()) return e;
    if (w.n > 3) {
      if (auto e = parse_data(w, 3, 8, f); !e.ok()) return e;
    } else if (f.error) {
      f.length = kCanErrDlc;
    }
  } else if (cmd == "rtr") {
    if (w.n != 4) return fail(CodecErrc::syntax, kRtrUsage);
    if (auto e = parse_id(w[1], f); !e.ok()) return e;
    if (f.error) return fail(CodecErrc::bad_id, w[1]);
    if (auto e = parse_timestamp(w[2], f.timestamp_ns); !e.ok()) return e;
    std::uint32_t dlc = 0;
    if (!decimal(w[3], dlc) || dlc > 8) return fail(CodecErrc::bad_length, w[3], 8);
    f.remote = true;
    f.length = static_cast<std::uint8_t>(dlc);
  } else if (cmd == "fdframe") {
    if (w.n < 4 || w.overflow) return fail(CodecErrc::syntax, kFdFrameUsage);
    if (auto e = parse_id(w[1], f); !e.ok()) return e;
    if (f.error || f.remote) return fail(CodecErrc::bad_id, w[1]);
    if (auto e = parse_fd_flags(w[2], f); !e.ok()) return e;
    if (auto e = parse_timestamp(w[3], f.timestamp_ns); !e.ok()) return e;
    f.fd = true;
    if (w.n > 4) {
      if (auto e = parse_data(w, 4, 64, f); !e.ok()) return e;
      if (!valid_fd_length(f.length)) return fail(CodecErrc::bad_data, w[4]);
    }
  } else if (cmd == "error") {
    // The class is hex (the daemon writes at least 3 digits); the daemon sends no data.
    if (w.n < 3 || w.overflow) return fail(CodecErrc::syntax, kErrorUsage);
    std::uint32_t cls = 0;
    if (!hex(w[1], cls) || cls > kCanErrMask) return fail(CodecErrc::bad_id, w[1]);
    if (auto e = parse_timestamp(w[2], f.timestamp_ns); !e.ok()) return e;
    f.error = true;
    f.id = cls;
    f.length = kCanErrDlc;
    if (w.n > 3) {
      if (auto e = parse_data(w, 3, 8, f); !e.ok()) return e;
    }
  } else {
    return fail(CodecErrc::syntax, kFrameUsage);
  }
  clear_remote_data(f);
  out = f;
  return {};
}

Incoming classify_incoming(std::string_view body, CanFrame& out) noexcept {
  const auto starts = [&](std::string_view p) { return body.substr(0, p.size()) == p; };
  if (starts("frame ") || starts("rtr ") || starts("fdframe ")) {
    return decode_frame(body, out).ok() ? Incoming::frame : Incoming::malformed;
  }
  // "< error 040 1680000000.123456 >" is an error frame, "< error no such bus >" a reply.
  if (starts("error ") && decode_frame(body, out).ok()) return Incoming::frame;
  return Incoming::reply;
}

std::optional<std::string> parse_send(std::string_view body, CanFrame& out) {
  if (const auto e = decode_send(body, out); !e.ok()) return describe(e);
  return std::nullopt;
}

std::optional<std::string> parse_frame(std::string_view body, CanFrame& out) {
  if (const auto e = decode_frame(body, out); !e.ok()) return describe(e);
  return std::nullopt;
}

}  // namespace vvs::can
