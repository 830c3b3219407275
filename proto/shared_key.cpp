#include "proto/shared_key.hpp"

#include <cctype>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <sodium.h>
#include <sys/stat.h>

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
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) throw KeyError(name + ": cannot be read (does it exist?)");
  if (!S_ISREG(st.st_mode)) throw KeyError(name + ": not a regular file");
  if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw KeyError(name + " has mode " + mode +
                   ": it must not be accessible by group or others; run: chmod 600 " +
                   file.string());
  }
  std::ifstream in(file);
  if (!in) throw KeyError(name + ": cannot be opened");
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string text = buffer.str();
  std::string hex;
  for (char c : text) {
    if (!std::isspace(static_cast<unsigned char>(c))) hex.push_back(c);
  }
  sodium_memzero(text.data(), text.size());
  Bytes b{};
  std::size_t decoded = 0;
  const bool ok =
      hex.size() == 2 * kBytes &&
      sodium_hex2bin(b.data(), b.size(), hex.data(), hex.size(), nullptr, &decoded, nullptr) == 0 &&
      decoded == kBytes;
  const auto got = hex.size();
  sodium_memzero(hex.data(), hex.size());
  if (!ok) {
    throw KeyError(name + ": expected 64 hexadecimal characters (a 256-bit key), got " +
                   std::to_string(got) + " non-blank characters");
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
