#include "proto/shared_key.hpp"

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/atomic_file.hpp"
#include "proto/sodium_init.hpp"

namespace vvs::proto {
namespace {

std::uint32_t derive_id(const SharedKey::Bytes& key) {
  static constexpr char kLabel[] = "vvs-key-id";
  std::array<std::uint8_t, sizeof(kLabel) - 1 + SharedKey::kBytes> input{};
  std::copy(kLabel, kLabel + sizeof(kLabel) - 1, input.begin());
  std::copy(key.begin(), key.end(), input.begin() + sizeof(kLabel) - 1);
  std::array<std::uint8_t, 16> digest{};
  crypto_generichash(digest.data(), digest.size(), input.data(), input.size(), nullptr, 0);
  sodium_memzero(input.data(), input.size());
  return (std::uint32_t{digest[0]} << 24) | (std::uint32_t{digest[1]} << 16) |
         (std::uint32_t{digest[2]} << 8) | std::uint32_t{digest[3]};
}

}  // namespace

SharedKey::SharedKey(const Bytes& bytes) : bytes_(bytes), id_(0) {
  ensure_sodium();
  id_ = derive_id(bytes_);
}

SharedKey::~SharedKey() {
  sodium_memzero(bytes_.data(), bytes_.size());
}

SharedKey SharedKey::generate() {
  ensure_sodium();
  Bytes b{};
  randombytes_buf(b.data(), b.size());
  SharedKey key(b);
  sodium_memzero(b.data(), b.size());
  return key;
}

SharedKey SharedKey::load(const std::filesystem::path& file) {
  const std::string name = "key file " + file.string();
  // One descriptor for every check and the read: no window for swapping the file,
  // and no following a symbolic link to somewhere else.
  const int fd = ::open(file.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ELOOP) throw KeyError(name + ": is a symbolic link; name the file itself");
    throw KeyError(name + ": cannot be read (" + std::strerror(errno) + ")");
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) throw KeyError(name + ": not a regular file");
  if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw KeyError(name + " has mode " + mode +
                   ": it must not be accessible by group or others; run: chmod 600 " +
                   file.string());
  }
  if (st.st_uid != ::geteuid() && st.st_uid != 0) {
    throw KeyError(name + ": owned by uid " + std::to_string(st.st_uid) +
                   ", not by this user (uid " + std::to_string(::geteuid()) + ") or root");
  }
  // The key text never leaves this buffer, which is wiped before returning.
  std::array<char, 512> text{};
  std::size_t used = 0;
  for (;;) {
    const ssize_t n = ::read(fd, text.data() + used, text.size() - used);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw KeyError(name + ": read failed (" + std::strerror(errno) + ")");
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
    if (used == text.size()) {
      sodium_memzero(text.data(), text.size());
      throw KeyError(name + ": too large for a key file (expected 64 hexadecimal characters)");
    }
  }
  std::array<char, 2 * kBytes> hex{};
  std::size_t digits = 0;
  bool only_hex = true;
  for (std::size_t i = 0; i < used; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (std::isspace(c)) continue;
    if (!std::isxdigit(c)) only_hex = false;
    if (digits < hex.size()) hex[digits] = static_cast<char>(c);
    ++digits;
  }
  sodium_memzero(text.data(), text.size());
  Bytes b{};
  std::size_t decoded = 0;
  const bool ok =
      only_hex && digits == hex.size() &&
      sodium_hex2bin(b.data(), b.size(), hex.data(), hex.size(), nullptr, &decoded, nullptr) == 0 &&
      decoded == kBytes;
  sodium_memzero(hex.data(), hex.size());
  if (!ok) {
    throw KeyError(name + ": expected 64 hexadecimal characters (a 256-bit key), got " +
                   std::to_string(digits) + " non-blank characters" +
                   (only_hex ? "" : ", some not hexadecimal"));
  }
  SharedKey key(b);
  sodium_memzero(b.data(), b.size());
  return key;
}

void SharedKey::save(const std::filesystem::path& file) const {
  std::string hex(2 * kBytes + 1, '\0');
  sodium_bin2hex(hex.data(), hex.size(), bytes_.data(), bytes_.size());
  hex.back() = '\n';
  write_file_atomically(file, hex, 0600);
  sodium_memzero(hex.data(), hex.size());
}

}  // namespace vvs::proto
