#pragma once
// A UDP socket and its addresses (IPv4 or IPv6, numeric or resolved host names).
// Construction resolves and binds (not real-time safe); send/receive are plain
// syscalls with no allocation.

#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>

#include <sys/socket.h>

namespace vvs::proto {

class NetworkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct UdpAddress {
  sockaddr_storage storage{};
  socklen_t length = 0;

  // Throws NetworkError naming host and port if it cannot be resolved.
  static UdpAddress resolve(const std::string& host, std::uint16_t port);
  std::string to_string() const;
  std::uint16_t port() const;
};

class UdpSocket {
 public:
  // Binds to `local` (port 0: the kernel picks one; see local_address()).
  explicit UdpSocket(const UdpAddress& local);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  // 0 on success, else the errno value (the datagram is dropped, as UDP does).
  int send_to(std::span<const std::uint8_t> datagram, const UdpAddress& to) noexcept;

  // Waits up to timeout_ms (-1: forever) for one datagram. Returns its real size,
  // which may exceed buffer.size() (then only the first buffer.size() bytes were
  // kept: an oversized datagram); nullopt on time-out or interruption by a signal.
  std::optional<std::size_t> receive(std::span<std::uint8_t> buffer, int timeout_ms,
                                     UdpAddress* from);

  UdpAddress local_address() const;
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

}  // namespace vvs::proto
