#include "hw/can/socketcand_codec.hpp"

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <vector>

#include <poll.h>
#include <sys/socket.h>

namespace vvs::can {
namespace {

std::vector<std::string_view> words(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && s[i] == ' ') ++i;
    const std::size_t start = i;
    while (i < s.size() && s[i] != ' ') ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

bool hex(std::string_view s, std::uint32_t& v) {
  if (s.empty() || s.size() > 8) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, 16);
  return ec == std::errc() && p == s.data() + s.size();
}

// The id field: up to 3 hex digits standard, 8 extended (flags may ride in it).
std::optional<std::string> parse_id(std::string_view w, CanFrame& f) {
  std::uint32_t raw = 0;
  if (!hex(w, raw)) return "bad CAN id '" + std::string(w) + "'";
  f.extended = w.size() == 8 || (raw & kCanEffFlag) != 0;
  f.remote = (raw & kCanRtrFlag) != 0;
  f.error = (raw & kCanErrFlag) != 0;
  f.id = raw & (f.extended ? 0x1FFFFFFFu : 0x7FFu);
  if (!f.extended && (raw & 0x1FFFFFFFu) > 0x7FF) return "standard CAN id above 0x7FF";
  return std::nullopt;
}

std::string id_text(const CanFrame& f) {
  char buf[16];
  std::uint32_t raw = f.id | (f.remote ? kCanRtrFlag : 0) | (f.error ? kCanErrFlag : 0);
  if (f.extended) {
    std::snprintf(buf, sizeof buf, "%08X", raw);
  } else {
    std::snprintf(buf, sizeof buf, "%03X", raw & 0x7FFu);
  }
  return buf;
}

}  // namespace

std::optional<std::string> SocketcandFramer::next() {
  for (;;) {
    const auto open = buffer_.find('<');
    if (open == std::string::npos) {
      dropped_ += buffer_.size();
      buffer_.clear();
      return std::nullopt;
    }
    if (open > 0) {
      dropped_ += open;
      buffer_.erase(0, open);
    }
    const auto close = buffer_.find('>');
    if (close == std::string::npos) {
      if (buffer_.size() > kMaxMessage) {  // never closed: drop it
        dropped_ += buffer_.size();
        buffer_.clear();
      }
      return std::nullopt;
    }
    std::string body = buffer_.substr(1, close - 1);
    buffer_.erase(0, close + 1);
    const auto b = body.find_first_not_of(' ');
    const auto e = body.find_last_not_of(' ');
    if (b == std::string::npos) continue;  // "< >": nothing
    return body.substr(b, e - b + 1);
  }
}

std::optional<std::string> read_message(int fd, SocketcandFramer& framer, int timeout_ms,
                                        bool* closed) {
  if (closed != nullptr) *closed = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    if (auto m = framer.next()) return m;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          end - std::chrono::steady_clock::now())
                          .count();
    pollfd p{fd, POLLIN, 0};
    if (left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) return std::nullopt;
    char buf[4096];
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
      if (closed != nullptr) *closed = true;
      return std::nullopt;
    }
    if (n > 0) framer.feed(std::string_view(buf, static_cast<std::size_t>(n)));
  }
}

std::string format_send(const CanFrame& f) {
  std::string s = "< send " + id_text(f) + " " + std::to_string(f.length);
  char buf[4];
  for (std::size_t i = 0; i < f.length; ++i) {
    std::snprintf(buf, sizeof buf, " %02X", f.data[i]);
    s += buf;
  }
  return s + " >";
}

std::string format_frame(const CanFrame& f) {
  char ts[40];
  std::snprintf(ts, sizeof ts, "%lld.%06lld",
                static_cast<long long>(f.timestamp_ns / 1'000'000'000),
                static_cast<long long>((f.timestamp_ns % 1'000'000'000) / 1000));
  std::string s = "< frame " + id_text(f) + " " + ts + " ";
  char buf[3];
  for (std::size_t i = 0; i < f.length; ++i) {
    std::snprintf(buf, sizeof buf, "%02X", f.data[i]);
    s += buf;
  }
  return s + " >";
}

std::optional<std::string> parse_send(std::string_view body, CanFrame& out) {
  const auto w = words(body);
  if (w.size() < 3 || w[0] != "send") return "expected 'send <id> <length> <bytes...>'";
  CanFrame f;
  if (auto err = parse_id(w[1], f)) return err;
  std::uint32_t n = 0;
  if (!hex(w[2], n) || n > 8) return "bad length '" + std::string(w[2]) + "' (0..8)";
  if (w.size() != 3 + n) {
    return "length " + std::to_string(n) + " but " + std::to_string(w.size() - 3) + " data bytes";
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    std::uint32_t byte = 0;
    if (w[3 + i].size() > 2 || !hex(w[3 + i], byte))
      return "bad data byte '" + std::string(w[3 + i]) + "'";
    f.data[i] = static_cast<std::uint8_t>(byte);
  }
  f.length = static_cast<std::uint8_t>(n);
  out = f;
  return std::nullopt;
}

std::optional<std::string> parse_frame(std::string_view body, CanFrame& out) {
  const auto w = words(body);
  if (w.size() < 3 || w.size() > 4 || w[0] != "frame") {
    return "expected 'frame <id> <seconds.micros> [data]'";
  }
  CanFrame f;
  if (auto err = parse_id(w[1], f)) return err;
  const auto dot = w[2].find('.');
  long long sec = 0, usec = 0;
  const auto sec_part = w[2].substr(0, dot);
  if (std::from_chars(sec_part.data(), sec_part.data() + sec_part.size(), sec).ec != std::errc()) {
    return "bad timestamp '" + std::string(w[2]) + "'";
  }
  if (dot != std::string_view::npos) {
    auto frac = std::string(w[2].substr(dot + 1));
    frac.resize(6, '0');
    if (std::from_chars(frac.data(), frac.data() + 6, usec).ec != std::errc()) {
      return "bad timestamp '" + std::string(w[2]) + "'";
    }
  }
  f.timestamp_ns = sec * 1'000'000'000 + usec * 1000;
  if (w.size() == 4) {
    const auto d = w[3];
    if (d.size() % 2 != 0 || d.size() > 16) return "bad data '" + std::string(d) + "'";
    for (std::size_t i = 0; i < d.size() / 2; ++i) {
      std::uint32_t byte = 0;
      if (!hex(d.substr(2 * i, 2), byte)) return "bad data '" + std::string(d) + "'";
      f.data[i] = static_cast<std::uint8_t>(byte);
    }
    f.length = static_cast<std::uint8_t>(d.size() / 2);
  }
  out = f;
  return std::nullopt;
}

}  // namespace vvs::can
