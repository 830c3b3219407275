#include "hw/can/candump_format.hpp"

#include "hw/can/can_error.hpp"
#include "hw/can/text_writer.hpp"

namespace vvs::can {
std::size_t format_candump_line(const CanFrame& f, std::string_view interface, char* out,
                                std::size_t cap) noexcept {
  TextWriter o(out, cap);
  const std::int64_t t = f.timestamp_ns < 0 ? 0 : f.timestamp_ns;
  o.put('(');
  o.dec(static_cast<std::uint64_t>(t / 1'000'000'000), 10);
  o.put('.');
  o.dec(static_cast<std::uint64_t>((t % 1'000'000'000) / 1000), 6);
  o.str(") ");
  o.str(interface);
  o.put(' ');
  const std::size_t len = f.length > (f.fd ? 64u : 8u) ? (f.fd ? 64u : 8u) : f.length;
  if (f.error) {
    o.hex((f.id & kCanErrMask) | kCanErrFlag, 8);
  } else if (f.extended) {
    o.hex(f.id & kCanEffMask, 8);
  } else {
    o.hex(f.id & kCanSffMask, 3);
  }
  o.put('#');
  if (f.remote && !f.fd && !f.error) {
    o.put('R');
    if (f.length > 0 && f.length <= 8) o.put(static_cast<char>('0' + f.length));
  } else {
    if (f.fd) {
      o.put('#');
      o.hex(f.fd_flags & 0xFu);
    }
    for (std::size_t i = 0; i < len; ++i) o.byte(f.data[i]);
  }
  o.put('\n');
  return o.done();
}

std::string candump_line(const CanFrame& f, std::string_view interface) {
  char buf[256];
  const std::size_t n = format_candump_line(f, interface, buf, sizeof buf);
  return n == 0 ? std::string() : std::string(buf, n - 1);
}

}  // namespace vvs::can
