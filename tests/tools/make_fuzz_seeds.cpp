// vvs-fuzz-seeds DIR: writes the seed corpus of fuzz_datagram: genuine sealed
// datagrams (mode byte 0) and bare payloads (mode byte 1) of every message.
#include <cstdio>
#include <fstream>
#include <string>

#include "fuzz/fuzz_key.hpp"
#include "proto/secure_channel.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: vvs-fuzz-seeds DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  auto write = [&](const std::string& name, std::uint8_t mode, const std::uint8_t* p,
                   std::size_t n) {
    std::ofstream out(dir + "/" + name, std::ios::binary);
    out.put(static_cast<char>(mode));
    out.write(reinterpret_cast<const char*>(p), static_cast<std::streamsize>(n));
  };
  vvs::proto::SecureSender tx(vvs::fuzz::fuzz_key(), vvs::proto::PeerRole::host, 1400,
                              vvs::proto::make_session_id(1000, 1));
  const std::pair<const char*, vvs::v1::Envelope> messages[] = {
      {"command", vvs::test::full_command()},
      {"telemetry", vvs::test::full_telemetry()},
      {"heartbeat", vvs::test::full_heartbeat()}};
  for (auto [name, env] : messages) {
    const auto d = tx.seal(env);
    write(std::string("datagram-") + name, 0, d.data(), d.size());
    const auto payload = env.SerializeAsString();
    write(std::string("payload-") + name, 1, reinterpret_cast<const std::uint8_t*>(payload.data()),
          payload.size());
  }
  std::printf("wrote 6 seeds to %s\n", dir.c_str());
  return 0;
}
