#include "hw/can/socketcan_bus.hpp"

#include <cerrno>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include "hw/can/can_error.hpp"
#include "hw/can/socketcan_frame.hpp"

namespace vvs::can {
namespace {

bool plausible_interface_name(const std::string& n) {
  if (n.empty() || n.size() >= IFNAMSIZ || n == "." || n == "..") return false;
  for (const char c : n) {
    if (c == '/' || c == ':' || c <= ' ' || c > '~') return false;
  }
  return true;
}

}  // namespace

SocketCanBus::SocketCanBus(std::string interface, SocketCanOptions options)
    : interface_(std::move(interface)), options_(std::move(options)) {
  if (!plausible_interface_name(interface_)) {
    throw std::invalid_argument("SocketCAN interface name '" + interface_ +
                                "' is not valid (1 to 15 characters, no '/', ':' or spaces)");
  }
  for (const auto& f : options_.filters) {
    const std::uint32_t max = f.extended ? CAN_EFF_MASK : CAN_SFF_MASK;
    if (f.id > max || f.mask > max) {
      throw std::invalid_argument(name() + ": filter id/mask above " +
                                  (f.extended ? "0x1FFFFFFF" : "0x7FF"));
    }
  }
}

SocketCanBus::~SocketCanBus() {
  if (fd_ >= 0) ::close(fd_);
}

void SocketCanBus::fail(const std::string& what, int err) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  state_ = BusState::disconnected;
  throw std::runtime_error(name() + ": " + what + ": " + std::strerror(err));
}

void SocketCanBus::open() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT) {
      fail("cannot create a CAN socket for interface " + interface_ +
               " (the kernel lacks CAN support: no AF_CAN; load the can and can_raw modules)",
           err);
    }
    fail("cannot create a CAN socket for interface " + interface_, err);
  }
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, interface_.c_str(), interface_.size() + 1);
  if (::ioctl(fd_, SIOCGIFINDEX, &ifr) != 0) fail("no interface " + interface_, errno);
  const int index = ifr.ifr_ifindex;
  if (::ioctl(fd_, SIOCGIFMTU, &ifr) != 0) fail("cannot read the MTU of " + interface_, errno);
  if (ifr.ifr_mtu != CAN_MTU && ifr.ifr_mtu != CANFD_MTU) {
    fail(interface_ + " is not a CAN interface (MTU " + std::to_string(ifr.ifr_mtu) + ")", EINVAL);
  }
  if (options_.fd && ifr.ifr_mtu != CANFD_MTU) {
    fail(interface_ + " carries classic CAN only (MTU 16); CAN FD needs MTU 72", EINVAL);
  }
  if (::ioctl(fd_, SIOCGIFFLAGS, &ifr) != 0) fail("cannot read the flags of " + interface_, errno);
  if (!(ifr.ifr_flags & IFF_UP)) fail(interface_ + " is down", ENETDOWN);

  if (!options_.filters.empty()) {
    std::vector<can_filter> k;
    for (const auto& f : options_.filters) {
      // The EFF flag in the mask keeps standard filters off extended frames and back.
      k.push_back({f.extended ? f.id | CAN_EFF_FLAG : f.id, f.mask | CAN_EFF_FLAG});
    }
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, k.data(),
                     static_cast<socklen_t>(k.size() * sizeof(can_filter))) != 0) {
      fail("cannot set the receive filters", errno);
    }
  }
  const can_err_mask_t errors = CAN_ERR_MASK;
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errors, sizeof errors) != 0) {
    fail("cannot enable error frames", errno);
  }
  if (options_.fd) {
    const int on = 1;
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) != 0) {
      fail("cannot enable CAN FD frames (CAN_RAW_FD_FRAMES)", errno);
    }
  }
  const int on = 1;
  if (::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) != 0) {
    fail("cannot enable receive timestamps", errno);
  }
  ::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on);  // a count only: optional
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = index;
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    fail("cannot bind to " + interface_, errno);
  }
  state_ = BusState::active;
}

SendStatus SocketCanBus::send(const CanFrame& f) noexcept {
  if (fd_ < 0) return SendStatus::disconnected;
  if (f.fd && !options_.fd) return SendStatus::invalid;
  canfd_frame k;
  const std::size_t size = to_kernel(f, k);
  if (size == 0) return SendStatus::invalid;
  for (;;) {
    const ssize_t n = ::send(fd_, &k, size, MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(size)) {
      if (state_ == BusState::disconnected) state_ = BusState::active;  // the interface is back
      return SendStatus::ok;
    }
    if (n >= 0) return SendStatus::invalid;  // a raw CAN socket writes whole frames or nothing
    switch (errno) {
      case EINTR:
        continue;
      case EAGAIN:
      case ENOBUFS:  // the interface's transmit queue is full
        return SendStatus::queue_full;
      case ENETDOWN:
      case ENODEV:
      case ENXIO:
        state_ = BusState::disconnected;
        return SendStatus::disconnected;
      case EINVAL:
      case EMSGSIZE:
        return SendStatus::invalid;
      default:
        return SendStatus::disconnected;
    }
  }
}

bool SocketCanBus::receive(CanFrame& out) noexcept {
  if (fd_ < 0) return false;
  for (;;) {
    canfd_frame k;
    iovec iov{&k, sizeof k};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == ENETDOWN || errno == ENODEV) state_ = BusState::disconnected;
      return false;
    }
    std::int64_t stamp = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec ts;
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        stamp = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        std::memcpy(&rx_overflows_, CMSG_DATA(c), sizeof rx_overflows_);
      }
    }
    if ((msg.msg_flags & MSG_TRUNC) || !from_kernel(k, static_cast<std::size_t>(n), out)) {
      ++malformed_;
      continue;
    }
    out.timestamp_ns = stamp;
    if (state_ == BusState::disconnected) state_ = BusState::active;  // the interface is back
    state_ = next_bus_state(state_, out);
    return true;
  }
}

}  // namespace vvs::can
