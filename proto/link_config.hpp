#pragma once
// The `link:` section both binaries share: where this side listens, where the
// peer is, the key file and the datagram limit. Set-up only, not real-time safe.
//
//   link:
//     bind_address: 127.0.0.1     # default loopback
//     bind_port: 47001
//     peer_address: 127.0.0.1
//     peer_port: 47002
//     key_file: link.key          # relative to the config file; mode 0600
//     max_datagram_bytes: 1400    # optional, [122, 65507]

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "common/config_reader.hpp"
#include "proto/secure_endpoint.hpp"
#include "proto/shared_key.hpp"

namespace vvs::proto {

struct LinkConfig {
  std::string bind_address = "127.0.0.1";
  std::uint16_t bind_port = 0;
  std::string peer_address = "127.0.0.1";
  std::uint16_t peer_port = 0;
  std::filesystem::path key_file;
  std::size_t max_datagram_bytes = kDefaultMaxDatagramBytes;
};

// Reads the section and validates it whole: addresses resolve to one family and the
// key file loads (permissions included). Throws ConfigError naming file and key.
LinkConfig read_link_config(ConfigSection section);

// Everything a side needs to talk: the loaded key, the resolved peer, and (once
// opened) the bound endpoint.
struct Link {
  SharedKey key;
  UdpAddress bind;
  UdpAddress peer;
  std::size_t max_datagram_bytes;

  // Loads the key (refusing loose permissions) and resolves both addresses; binds
  // nothing, so --check-config can run beside a live instance. Throws KeyError or
  // NetworkError with the file or address named.
  static Link prepare(const LinkConfig& config);
  // Binds the socket. Throws NetworkError if the port is taken.
  std::unique_ptr<SecureEndpoint> open(PeerRole self, PeerRole peer_role) const;
};

}  // namespace vvs::proto
