#pragma once
// libsodium must be initialised once before use; sodium_init is thread-safe and
// idempotent. Throws if the library cannot start (no entropy source).

#include <stdexcept>

#include <sodium.h>

namespace vvs::proto {

inline void ensure_sodium() {
  static const bool ok = sodium_init() >= 0;
  if (!ok) throw std::runtime_error("libsodium failed to initialise");
}

}  // namespace vvs::proto
