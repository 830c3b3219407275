#pragma once
// The pre-shared 256-bit key both peers authenticate datagrams with.
// Loading refuses key files that group or others could read. Not real-time safe.

#include <array>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace vvs::proto {

class KeyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SharedKey {
 public:
  static constexpr std::size_t kBytes = 32;
  using Bytes = std::array<std::uint8_t, kBytes>;

  explicit SharedKey(const Bytes& bytes);
  SharedKey(const SharedKey&) = default;
  SharedKey& operator=(const SharedKey&) = default;
  ~SharedKey();

  // A fresh random key (libsodium's CSPRNG).
  static SharedKey generate();
  // Reads a key file: 64 hexadecimal characters, optional surrounding white space.
  // Throws KeyError if the file is missing, malformed, not a regular file, or has
  // any group/other permission bit set.
  static SharedKey load(const std::filesystem::path& file);
  // Writes the key file atomically with mode 0600.
  void save(const std::filesystem::path& file) const;

  const Bytes& bytes() const { return bytes_; }
  // Names the key in each datagram without revealing it: the first 4 bytes of
  // BLAKE2b("vvs-key-id" || key). A receiver tells "wrong key" from "forged" by it.
  std::uint32_t id() const { return id_; }

 private:
  Bytes bytes_;
  std::uint32_t id_;
};

}  // namespace vvs::proto
