// vvs-candump: logs every frame of a socketcand server's bus (fakecan-hub, or a
// socketcand daemon) in candump's -L log format, one line per frame:
//   vvs-candump [--host 127.0.0.1] [--port 29536] [--bus can0] [-n COUNT] [-o FILE]
// Stops after COUNT frames (error frames count), on SIGINT/SIGTERM (exit 0, the
// log flushed), or when the server goes away (exit 1). Once it listens it says
// so on stderr ("vvs-candump: listening on can0@HOST:PORT"); the log goes to
// stdout unless -o names a file. Not real-time.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include <CLI/CLI.hpp>
#include <poll.h>

#include "common/process.hpp"
#include "hw/can/candump_format.hpp"
#include "hw/can/socketcand_bus.hpp"

int main(int argc, char** argv) {
  CLI::App app{"vvs-candump: log a socketcand bus in candump's -L format."};
  std::string host = "127.0.0.1", bus_name = "can0", file;
  int port = 29536;
  long long count = 0;
  app.add_option("--host", host, "socketcand server (fakecan-hub) address");
  app.add_option("--port", port, "its TCP port")->check(CLI::Range(1, 65535));
  app.add_option("--bus", bus_name, "the bus to log");
  app.add_option("-n,--count", count, "exit after COUNT frames (0: never)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("-o,--output", file, "log file (default: stdout)");
  CLI11_PARSE(app, argc, argv);

  std::FILE* out = stdout;
  if (!file.empty()) {
    out = std::fopen(file.c_str(), "w");
    if (out == nullptr) {
      std::fprintf(stderr, "vvs-candump: cannot write %s: %s\n", file.c_str(),
                   std::strerror(errno));
      return 1;
    }
  }
  vvs::install_stop_signals();
  vvs::can::SocketcandBus bus(host, static_cast<std::uint16_t>(port), bus_name);
  try {
    bus.open();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vvs-candump: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "vvs-candump: listening on %s\n", bus.name().c_str());
  std::fflush(stderr);

  long long logged = 0;
  int rc = 0;
  vvs::can::CanFrame f;
  char line[256];
  while (!vvs::stop_requested() && (count == 0 || logged < count)) {
    while ((count == 0 || logged < count) && bus.receive(f)) {
      const std::size_t n = vvs::can::format_candump_line(f, bus_name, line, sizeof line);
      std::fwrite(line, 1, n, out);
      ++logged;
    }
    std::fflush(out);
    if (bus.state() == vvs::can::BusState::disconnected) {
      std::fprintf(stderr, "vvs-candump: %s: the server closed the connection\n",
                   bus.name().c_str());
      rc = 1;
      break;
    }
    if (count != 0 && logged >= count) break;
    pollfd p{bus.native_handle(), POLLIN, 0};
    ::poll(&p, 1, 200);  // a stop signal interrupts it
  }
  std::fflush(out);
  if (out != stdout && std::fclose(out) != 0) {
    std::fprintf(stderr, "vvs-candump: cannot write %s: %s\n", file.c_str(), std::strerror(errno));
    return 1;
  }
  return rc;
}
