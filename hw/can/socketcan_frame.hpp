#pragma once
// CanFrame <-> the kernel's struct can_frame / canfd_frame (linux/can.h), for
// SocketCanBus. Kept apart so the conversion is tested on kernels without
// AF_CAN. Real-time safe.

#include <cstddef>
#include <cstring>

#include <linux/can.h>

#include "hw/can/can_error.hpp"
#include "hw/can/can_frame.hpp"

namespace vvs::can {

// Fills `k` for write(): returns the bytes to write (CAN_MTU or CANFD_MTU), or 0
// if the frame cannot be sent (see sendable()).
inline std::size_t to_kernel(const CanFrame& f, canfd_frame& k) noexcept {
  if (!sendable(f)) return 0;
  std::memset(&k, 0, sizeof k);
  k.can_id = f.extended ? (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG : f.id & CAN_SFF_MASK;
  if (f.remote) k.can_id |= CAN_RTR_FLAG;
  k.len = f.length;
  if (!f.remote) std::memcpy(k.data, f.data.data(), f.length);
  if (!f.fd) return CAN_MTU;
  k.flags = f.fd_flags & (CANFD_BRS | CANFD_ESI);
  return CANFD_MTU;
}

// Reads what recv() gave: `n` is its size (CAN_MTU or CANFD_MTU). False for
// anything else (the frame is not touched then). timestamp_ns is left 0.
inline bool from_kernel(const canfd_frame& k, std::size_t n, CanFrame& f) noexcept {
  if (n != CAN_MTU && n != CANFD_MTU) return false;
  const bool fd = n == CANFD_MTU;
  if (k.len > (fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN)) return false;
  f = CanFrame{};
  f.fd = fd;
  f.length = k.len;
  if (k.can_id & CAN_ERR_FLAG) {
    f.error = true;
    f.id = k.can_id & CAN_ERR_MASK;
  } else {
    f.extended = (k.can_id & CAN_EFF_FLAG) != 0;
    f.remote = !fd && (k.can_id & CAN_RTR_FLAG) != 0;
    f.id = k.can_id & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  }
  if (fd) f.fd_flags = k.flags & (CANFD_BRS | CANFD_ESI);
  if (!f.remote) std::memcpy(f.data.data(), k.data, k.len);
  return true;
}

}  // namespace vvs::can
