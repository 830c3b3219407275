#pragma once
// Text into a caller's fixed buffer, for the frame formats the tick uses
// (socketcand commands, candump lines): no allocation; running out of room is
// reported by done() == 0, never a partial line taken for a whole one.

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace vvs::can {

class TextWriter {
 public:
  TextWriter(char* p, std::size_t cap) noexcept : p_(p), start_(p), end_(p + cap) {}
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
  // Upper-case hex, zero-padded to at least min_digits.
  void hex(std::uint32_t v, int min_digits = 1) noexcept {
    char tmp[8];
    int n = 0;
    do {
      tmp[n++] = kDigits[v & 0xF];
      v >>= 4;
    } while (v != 0 && n < 8);
    for (int i = n; i < min_digits; ++i) put('0');
    while (n > 0) put(tmp[--n]);
  }
  void byte(std::uint8_t b) noexcept {
    put(kDigits[b >> 4]);
    put(kDigits[b & 0xF]);
  }
  void dec(std::uint64_t v, int min_digits = 1) noexcept {
    char tmp[20];
    int n = 0;
    do {
      tmp[n++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    for (int i = n; i < min_digits; ++i) put('0');
    while (n > 0) put(tmp[--n]);
  }
  // Characters written, or 0 if the buffer was too small.
  std::size_t done() const noexcept { return full_ ? 0 : static_cast<std::size_t>(p_ - start_); }

 private:
  static constexpr char kDigits[] = "0123456789ABCDEF";
  char* p_;
  char* start_;
  char* end_;
  bool full_ = false;
};

}  // namespace vvs::can
