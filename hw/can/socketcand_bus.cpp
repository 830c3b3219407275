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

namespace vvs::can {
namespace {
constexpr std::size_t kMaxPendingOutput = 64 * 1024;
}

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

bool SocketcandBus::pump() noexcept {
  char buf[4096];
  for (;;) {
    const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      framer_.feed(std::string_view(buf, static_cast<std::size_t>(n)));
      continue;
    }
    if (n == 0) return false;
    return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
  }
}

SendStatus SocketcandBus::send(const CanFrame& f) noexcept {
  if (state_ == BusState::disconnected) return SendStatus::disconnected;
  if (f.length > 8 || f.fd) return SendStatus::invalid;  // raw mode carries classic frames
  pending_out_ += format_send(f);
  const ssize_t n =
      ::send(fd_, pending_out_.data(), pending_out_.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  if (n > 0) pending_out_.erase(0, static_cast<std::size_t>(n));
  if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
    state_ = BusState::disconnected;
    return SendStatus::disconnected;
  }
  if (pending_out_.size() > kMaxPendingOutput) {
    pending_out_.clear();
    return SendStatus::queue_full;
  }
  return SendStatus::ok;
}

bool SocketcandBus::receive(CanFrame& out) noexcept {
  if (state_ == BusState::disconnected) return false;
  if (!pump()) state_ = BusState::disconnected;
  while (auto m = framer_.next()) {
    if (m->rfind("frame ", 0) == 0) {
      if (!parse_frame(*m, out)) return true;
      ++malformed_;
    }
    // "< ok >", "< error ... >" and other replies are not frames.
  }
  return false;
}

}  // namespace vvs::can
