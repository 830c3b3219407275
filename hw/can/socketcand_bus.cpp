#include "hw/can/socketcand_bus.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "hw/can/can_error.hpp"

namespace vvs::can {

SocketcandBus::SocketcandBus(std::string host, std::uint16_t port, std::string bus,
                             int open_timeout_ms)
    : host_(std::move(host)),
      port_(port),
      bus_(std::move(bus)),
      open_timeout_ms_(open_timeout_ms) {}

SocketcandBus::~SocketcandBus() {
  if (fd_ >= 0) ::close(fd_);
}

std::string SocketcandBus::expect_reply(int timeout_ms) {
  bool closed = false;
  if (auto m = read_message(fd_, framer_, timeout_ms, &closed)) return *m;
  throw std::runtime_error(name() + (closed ? ": the socketcand server closed the connection"
                                            : ": no answer from the socketcand server within " +
                                                  std::to_string(timeout_ms) + " ms"));
}

void SocketcandBus::open() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  state_ = BusState::disconnected;
  framer_ = SocketcandFramer{};
  out_begin_ = out_end_ = 0;
  if (!out_) out_ = std::make_unique<char[]>(kMaxPendingOutput);

  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (::getaddrinfo(host_.c_str(), std::to_string(port_).c_str(), &hints, &found) != 0 || !found) {
    throw std::runtime_error(name() + ": cannot resolve " + host_);
  }
  fd_ = ::socket(found->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
  const int rc = fd_ < 0 ? -1 : ::connect(fd_, found->ai_addr, found->ai_addrlen);
  const int err = errno;
  ::freeaddrinfo(found);
  if (rc != 0) throw std::runtime_error(name() + ": cannot connect: " + std::strerror(err));
  const int one = 1;
  ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  auto say = [&](const std::string& text) {
    if (::send(fd_, text.data(), text.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(text.size())) {
      throw std::runtime_error(name() + ": cannot write to the socketcand server");
    }
  };
  if (const auto hi = expect_reply(open_timeout_ms_); hi != "hi") {
    throw std::runtime_error(name() + ": expected '< hi >' from the server, got '< " + hi + " >'");
  }
  say("< open " + bus_ + " >");
  if (const auto r = expect_reply(open_timeout_ms_); r != "ok") {
    throw std::runtime_error(name() + ": cannot open bus: < " + r + " >");
  }
  say("< rawmode >");
  if (const auto r = expect_reply(open_timeout_ms_); r != "ok") {
    throw std::runtime_error(name() + ": raw mode refused: < " + r + " >");
  }
  // From here on the socket is non-blocking: send()/receive() never wait.
  const int flags = ::fcntl(fd_, F_GETFL, 0);
  ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK);
  state_ = BusState::active;
}

bool SocketcandBus::read_some() noexcept {
  const auto room = framer_.prepare();  // never empty once next() ran dry
  for (;;) {
    const ssize_t n = ::recv(fd_, room.data(), room.size(), MSG_DONTWAIT);
    if (n > 0) {
      framer_.commit(static_cast<std::size_t>(n));
      return true;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK)) state_ = BusState::disconnected;
    return false;
  }
}

bool SocketcandBus::flush() noexcept {
  while (out_begin_ < out_end_) {
    const ssize_t n =
        ::send(fd_, out_.get() + out_begin_, out_end_ - out_begin_, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      out_begin_ += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    state_ = BusState::disconnected;
    return false;
  }
  if (out_begin_ == out_end_) out_begin_ = out_end_ = 0;
  return true;
}

SendStatus SocketcandBus::send(const CanFrame& f) noexcept {
  if (state_ == BusState::disconnected) return SendStatus::disconnected;
  char text[kMaxFormatted];
  const std::size_t len = format_send(f, text, sizeof text);
  if (len == 0) return SendStatus::invalid;
  if (state_ == BusState::bus_off) return SendStatus::bus_off;
  if (!flush()) return SendStatus::disconnected;
  std::size_t sent = 0;
  if (out_begin_ == out_end_) {  // nothing queued: straight to the socket
    for (;;) {
      const ssize_t n = ::send(fd_, text, len, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n >= 0) {
        sent = static_cast<std::size_t>(n);
        break;
      }
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      state_ = BusState::disconnected;
      return SendStatus::disconnected;
    }
    if (sent == len) return SendStatus::ok;
  }
  const std::size_t rest = len - sent;
  if (out_end_ + rest > kMaxPendingOutput) {
    if (out_end_ - out_begin_ + rest > kMaxPendingOutput) {
      // Only a frame nothing of which left yet may be refused; a partly sent one
      // always has room (the buffer is empty then).
      return SendStatus::queue_full;
    }
    std::memmove(out_.get(), out_.get() + out_begin_, out_end_ - out_begin_);
    out_end_ -= out_begin_;
    out_begin_ = 0;
  }
  std::memcpy(out_.get() + out_end_, text + sent, rest);
  out_end_ += rest;
  return SendStatus::ok;
}

bool SocketcandBus::receive(CanFrame& out) noexcept {
  if (state_ == BusState::disconnected) return false;
  // Output left over from a burst goes out even when nothing more is sent.
  if (out_begin_ != out_end_ && !flush()) return false;
  for (;;) {
    while (const auto m = framer_.next()) {
      switch (classify_incoming(*m, out)) {
        case Incoming::frame:
          state_ = next_bus_state(state_, out);
          return true;
        case Incoming::malformed:
          ++malformed_;
          break;
        case Incoming::reply:
          // "< ok >", "< echo >" and the like are not frames; "< error ... >" is
          // the server refusing something we sent.
          if (m->substr(0, 6) == "error ") ++server_errors_;
          break;
      }
    }
    if (!read_some()) return false;
  }
}

}  // namespace vvs::can
