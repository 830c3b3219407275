#pragma once
// What the datagram fuzz target and its seed maker agree on. The first input byte
// picks the mode: even = the rest is a datagram off the wire; odd = the rest is a
// payload, sealed with the fuzz key first, so the fuzzer explores everything after
// the MAC check (protobuf parsing, schema and command validation) too.

#include "support/link_fixtures.hpp"

namespace vvs::fuzz {

inline const proto::SharedKey& fuzz_key() {
  static const proto::SharedKey key = test::key_of(0x42);
  return key;
}

}  // namespace vvs::fuzz
