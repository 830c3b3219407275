#include "hw/can/candump_format.hpp"

#include "hw/can/can_error.hpp"

namespace vvs::can {
namespace {

constexpr char kHex[] = "0123456789ABCDEF";

class Line {
 public:
  Line(char* p, std::size_t cap) noexcept : p_(p), start_(p), end_(p + cap) {}
  void put(char c) noexcept {
    if (p_ == end_) {
      full_ = true;
      return;
    }
    *p_++ = c;
  }
  void str(std::string_view s) noexcept {
    for (const char c : s) put(c);
  }
  void hex(std::uint32_t v, int digits) noexcept {
    for (int i = digits - 1; i >= 0; --i) put(kHex[(v >> (4 * i)) & 0xF]);
  }
  void dec(std::uint64_t v, int min_digits) noexcept {
    char tmp[20];
    int n = 0;
    do {
      tmp[n++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    for (int i = n; i < min_digits; ++i) put('0');
    while (n > 0) put(tmp[--n]);
  }
  std::size_t done() const noexcept { return full_ ? 0 : static_cast<std::size_t>(p_ - start_); }

 private:
  char* p_;
  char* start_;
  char* end_;
  bool full_ = false;
};

}  // namespace

std::size_t format_candump_line(const CanFrame& f, std::string_view interface, char* out,
                                std::size_t cap) noexcept {
  Line o(out, cap);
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
      o.put(kHex[f.fd_flags & 0xF]);
    }
    for (std::size_t i = 0; i < len; ++i) {
      o.put(kHex[f.data[i] >> 4]);
      o.put(kHex[f.data[i] & 0xF]);
    }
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
