#include "proto/udp_socket.hpp"

#include <cerrno>
#include <cstring>

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <unistd.h>

namespace vvs::proto {

UdpAddress UdpAddress::resolve(const std::string& host, std::uint16_t port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  const std::string service = std::to_string(port);
  const int rc = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &found);
  if (rc != 0 || found == nullptr) {
    throw NetworkError("cannot resolve address '" + host + "' port " + service + ": " +
                       ::gai_strerror(rc));
  }
  UdpAddress a;
  std::memcpy(&a.storage, found->ai_addr, found->ai_addrlen);
  a.length = found->ai_addrlen;
  ::freeaddrinfo(found);
  return a;
}

std::string UdpAddress::to_string() const {
  char text[INET6_ADDRSTRLEN] = "?";
  if (storage.ss_family == AF_INET) {
    const auto* in = reinterpret_cast<const sockaddr_in*>(&storage);
    ::inet_ntop(AF_INET, &in->sin_addr, text, sizeof text);
    return std::string(text) + ":" + std::to_string(port());
  }
  if (storage.ss_family == AF_INET6) {
    const auto* in6 = reinterpret_cast<const sockaddr_in6*>(&storage);
    ::inet_ntop(AF_INET6, &in6->sin6_addr, text, sizeof text);
    return "[" + std::string(text) + "]:" + std::to_string(port());
  }
  return "?";
}

std::uint16_t UdpAddress::port() const {
  if (storage.ss_family == AF_INET) {
    return ntohs(reinterpret_cast<const sockaddr_in*>(&storage)->sin_port);
  }
  if (storage.ss_family == AF_INET6) {
    return ntohs(reinterpret_cast<const sockaddr_in6*>(&storage)->sin6_port);
  }
  return 0;
}

UdpSocket::UdpSocket(const UdpAddress& local) {
  fd_ = ::socket(local.storage.ss_family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw NetworkError(std::string("cannot create UDP socket: ") + std::strerror(errno));
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local.storage), local.length) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw NetworkError("cannot bind UDP " + local.to_string() + ": " + std::strerror(err));
  }
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

int UdpSocket::send_to(std::span<const std::uint8_t> datagram, const UdpAddress& to) noexcept {
  const ssize_t n = ::sendto(fd_, datagram.data(), datagram.size(), 0,
                             reinterpret_cast<const sockaddr*>(&to.storage), to.length);
  return n < 0 ? errno : 0;
}

std::optional<std::size_t> UdpSocket::receive(std::span<std::uint8_t> buffer, int timeout_ms,
                                              UdpAddress* from) {
  pollfd p{fd_, POLLIN, 0};
  const int ready = ::poll(&p, 1, timeout_ms);
  if (ready <= 0) {
    if (ready < 0 && errno != EINTR) {
      throw NetworkError(std::string("poll on UDP socket failed: ") + std::strerror(errno));
    }
    return std::nullopt;
  }
  UdpAddress sender;
  sender.length = sizeof sender.storage;
  // MSG_TRUNC makes Linux return the datagram's real length, so oversize is seen.
  const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), MSG_TRUNC | MSG_DONTWAIT,
                               reinterpret_cast<sockaddr*>(&sender.storage), &sender.length);
  if (n < 0) {
    if (errno == EAGAIN || errno == EINTR) return std::nullopt;
    throw NetworkError(std::string("recvfrom on UDP socket failed: ") + std::strerror(errno));
  }
  if (from != nullptr) *from = sender;
  return static_cast<std::size_t>(n);
}

UdpAddress UdpSocket::local_address() const {
  UdpAddress a;
  a.length = sizeof a.storage;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a.storage), &a.length);
  return a;
}

}  // namespace vvs::proto
