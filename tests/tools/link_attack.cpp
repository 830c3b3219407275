// vvs-link-attack: a man in the middle without the key, for the link tests and
// the demo. It relays the host's datagrams to the controller and records them;
// once the host has gone quiet it replays every recorded datagram and sends a
// battery of forgeries derived from them, one per rejection reason an outsider
// can provoke. It prints what it sent, so a test can compare with the counts
// the controller reports.
#include <cstdio>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/clock.hpp"
#include "proto/datagram.hpp"
#include "proto/replay_guard.hpp"
#include "proto/udp_socket.hpp"

namespace {

using Bytes = std::vector<std::uint8_t>;
using vvs::proto::UdpAddress;
using vvs::proto::UdpSocket;

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Relay host->controller datagrams, then replay them and send forgeries."};
  std::string listen_host = "127.0.0.1";
  std::uint16_t listen_port = 0;
  std::string to_host = "127.0.0.1";
  std::uint16_t to_port = 0;
  int idle_ms = 500;
  int max_wait_s = 60;
  app.add_option("--listen-port", listen_port, "port the host sends to")->required();
  app.add_option("--to-port", to_port, "the controller's port")->required();
  app.add_option("--listen-address", listen_host, "address to listen on");
  app.add_option("--to-address", to_host, "the controller's address");
  app.add_option("--idle-ms", idle_ms, "attack after the host is quiet this long");
  app.add_option("--max-wait-s", max_wait_s, "give up if the host sends nothing for this long");
  CLI11_PARSE(app, argc, argv);

  try {
    UdpSocket in(UdpAddress::resolve(listen_host, listen_port));
    UdpSocket out(UdpAddress::resolve(to_host, 0));
    const auto controller = UdpAddress::resolve(to_host, to_port);
    std::printf("link-attack: relaying %s -> %s\n", in.local_address().to_string().c_str(),
                controller.to_string().c_str());
    std::fflush(stdout);

    std::vector<Bytes> captured;
    Bytes buffer(70000);
    const auto give_up = vvs::monotonic_ns() + std::int64_t{max_wait_s} * 1'000'000'000;
    for (;;) {
      const auto n = in.receive(buffer, captured.empty() ? 100 : idle_ms, nullptr);
      if (!n) {
        if (!captured.empty()) break;
        if (vvs::monotonic_ns() > give_up) {
          std::fprintf(stderr, "link-attack: nothing to relay within %d s\n", max_wait_s);
          return 1;
        }
        continue;
      }
      captured.emplace_back(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(*n));
      out.send_to(captured.back(), controller);
    }

    // Replays: every genuine datagram once more, in order.
    for (const auto& d : captured) out.send_to(d, controller);

    // Forgeries, each derived from the last genuine datagram.
    const Bytes& g = captured.back();
    auto send = [&](const Bytes& d) { out.send_to(d, controller); };
    send({});                                // truncated
    send(Bytes(g.begin(), g.begin() + 20));  // truncated
    Bytes big = g;
    big.resize(20000, 0);  // oversized
    send(big);
    Bytes magic = g;
    magic[0] = 'X';  // bad_magic
    send(magic);
    Bytes version = g;
    version[2] = 99;  // bad_version
    send(version);
    Bytes length = g;
    length.push_back(0);  // bad_length
    send(length);
    Bytes key = g;
    key[4] ^= 0xff;  // unknown_key
    send(key);
    Bytes payload = g;
    payload[vvs::proto::kHeaderBytes] ^= 0x01;  // bad_mac: tampered payload
    send(payload);
    Bytes session = g;  // bad_mac: a "restarted sender" forged
    vvs::proto::store_be(session.data() + 8,
                         vvs::proto::make_session_id(
                             static_cast<std::uint64_t>(vvs::wall_time_ns() / 1000000) + 1000, 1),
                         8);
    vvs::proto::store_be(session.data() + 16, 1, 8);
    send(session);
    Bytes sequence = g;  // bad_mac: sequence pushed ahead
    vvs::proto::store_be(sequence.data() + 16, 1'000'000, 8);
    send(sequence);

    std::printf(
        "link-attack: summary relayed=%zu replayed=%zu truncated=2 oversized=1 "
        "bad_magic=1 bad_version=1 bad_length=1 unknown_key=1 bad_mac=3\n",
        captured.size(), captured.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "link-attack: %s\n", e.what());
    return 1;
  }
  return 0;
}
