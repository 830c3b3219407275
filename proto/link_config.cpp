#include "proto/link_config.hpp"

#include <optional>

namespace vvs::proto {

LinkConfig read_link_config(ConfigSection s) {
  LinkConfig c;
  c.bind_address = s.text("bind_address", c.bind_address);
  c.bind_port = static_cast<std::uint16_t>(s.integer("bind_port", 0, 65535));
  c.peer_address = s.text("peer_address", c.peer_address);
  c.peer_port = static_cast<std::uint16_t>(s.integer("peer_port", 1, 65535));
  c.key_file = s.path("key_file");
  c.max_datagram_bytes = static_cast<std::size_t>(
      s.integer("max_datagram_bytes", static_cast<std::int64_t>(kOverheadBytes + 64),
                static_cast<std::int64_t>(kLargestUdpPayload),
                static_cast<std::int64_t>(kDefaultMaxDatagramBytes)));
  // Validate everything now, in the one set-up step, so errors name the key.
  std::optional<UdpAddress> bind;
  std::optional<UdpAddress> peer;
  try {
    bind = UdpAddress::resolve(c.bind_address, c.bind_port);
  } catch (const NetworkError& e) {
    s.fail("bind_address", e.what());
  }
  try {
    peer = UdpAddress::resolve(c.peer_address, c.peer_port);
  } catch (const NetworkError& e) {
    s.fail("peer_address", e.what());
  }
  if (bind->storage.ss_family != peer->storage.ss_family) {
    s.fail("peer_address", "is " + peer->to_string() + ", another address family than " +
                               s.dotted("bind_address") + " " + bind->to_string());
  }
  try {
    SharedKey::load(c.key_file);
  } catch (const KeyError& e) {
    s.fail("key_file", e.what());
  }
  return c;
}

Link Link::prepare(const LinkConfig& c) {
  return Link{SharedKey::load(c.key_file), UdpAddress::resolve(c.bind_address, c.bind_port),
              UdpAddress::resolve(c.peer_address, c.peer_port), c.max_datagram_bytes};
}

std::unique_ptr<SecureEndpoint> Link::open(PeerRole self, PeerRole peer_role) const {
  return std::make_unique<SecureEndpoint>(
      key, EndpointOptions{bind, self, peer_role, max_datagram_bytes});
}

}  // namespace vvs::proto
