// fakecan-hub: a user-space CAN bus on loopback that speaks socketcand's raw
// mode, so CAN code can be tested on kernels without AF_CAN (no vcan). Every
// frame a client sends on a bus goes to every other raw-mode client of that bus,
// time-stamped by the hub. Single-threaded poll loop; not real-time.
//   fakecan-hub [--address 127.0.0.1] [--port 29536] [--bus can0 --bus can1]
// (--port 0: the kernel picks one; the hub prints "listening on HOST:PORT").
// Fault injection and the candump-format dump tool come with the drives work.
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "common/clock.hpp"
#include "common/process.hpp"
#include "hw/can/socketcand_codec.hpp"

namespace {

struct Client {
  int fd = -1;
  std::string bus;   // opened bus, empty before "< open >"
  bool raw = false;  // in raw mode: receives frames
  vvs::can::SocketcandFramer in;
  std::string out;  // pending output
  std::uint64_t dropped_frames = 0;
};

constexpr std::size_t kMaxPendingOutput = 1 << 20;  // a stalled client loses frames, not the hub

void queue(Client& c, const std::string& text) {
  if (c.out.size() + text.size() > kMaxPendingOutput) {
    ++c.dropped_frames;
    return;
  }
  c.out += text;
}

void handle(Client& c, std::string_view msg, const std::set<std::string>& buses,
            std::vector<std::unique_ptr<Client>>& all, std::uint64_t& frames) {
  const auto starts = [&](std::string_view p) { return msg.substr(0, p.size()) == p; };
  if (msg == "echo") return queue(c, "< echo >");
  if (starts("open ")) {
    const std::string bus(msg.substr(5));
    if (!c.bus.empty()) return queue(c, "< error a bus is already open >");
    if (!buses.contains(bus)) return queue(c, "< error no such bus " + bus + " >");
    c.bus = bus;
    return queue(c, "< ok >");
  }
  if (msg == "rawmode") {
    if (c.bus.empty()) return queue(c, "< error open a bus first >");
    c.raw = true;
    return queue(c, "< ok >");
  }
  if (starts("send ") || starts("sendrtr ") || starts("fdsend ")) {
    if (!c.raw) return queue(c, "< error not in raw mode >");
    vvs::can::CanFrame f;
    if (auto err = vvs::can::parse_send(msg, f)) return queue(c, "< error " + *err + " >");
    f.timestamp_ns = vvs::wall_time_ns();
    const std::string text = vvs::can::format_frame(f);
    ++frames;
    for (auto& other : all) {
      if (other.get() != &c && other->raw && other->bus == c.bus) queue(*other, text);
    }
    return;
  }
  queue(c, "< error unknown command >");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fakecan-hub: a socketcand-protocol CAN bus on loopback."};
  std::string address = "127.0.0.1";
  int port = 29536;
  std::vector<std::string> bus_names;
  app.add_option("--address", address, "IPv4 address to listen on (loopback by default)");
  app.add_option("--port", port, "TCP port (0: any)")->check(CLI::Range(0, 65535));
  app.add_option("--bus", bus_names, "bus names served (default can0 can1)");
  CLI11_PARSE(app, argc, argv);
  if (bus_names.empty()) bus_names = {"can0", "can1"};
  const std::set<std::string> buses(bus_names.begin(), bus_names.end());
  std::signal(SIGPIPE, SIG_IGN);
  vvs::install_stop_signals();

  const int listener = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  const int one = 1;
  ::setsockopt(listener, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(static_cast<std::uint16_t>(port));
  if (::inet_pton(AF_INET, address.c_str(), &sa.sin_addr) != 1) {
    std::fprintf(stderr, "fakecan-hub: --address %s is not an IPv4 address\n", address.c_str());
    return 2;
  }
  if (::bind(listener, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0 ||
      ::listen(listener, 16) != 0) {
    std::fprintf(stderr, "fakecan-hub: cannot listen on %s:%d: %s\n", address.c_str(), port,
                 std::strerror(errno));
    return 1;
  }
  socklen_t len = sizeof sa;
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&sa), &len);
  std::printf("fakecan-hub: listening on %s:%u, buses", address.c_str(), ntohs(sa.sin_port));
  for (const auto& b : buses) std::printf(" %s", b.c_str());
  std::printf("\n");
  std::fflush(stdout);

  std::vector<std::unique_ptr<Client>> clients;
  std::uint64_t frames = 0;
  while (!vvs::stop_requested()) {
    std::vector<pollfd> fds;
    fds.push_back({listener, POLLIN, 0});
    for (auto& c : clients)
      fds.push_back({c->fd, static_cast<short>(POLLIN | (c->out.empty() ? 0 : POLLOUT)), 0});
    if (::poll(fds.data(), fds.size(), 200) < 0 && errno != EINTR) break;
    if (fds[0].revents & POLLIN) {
      const int fd = ::accept4(listener, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd >= 0) {
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        auto c = std::make_unique<Client>();
        c->fd = fd;
        queue(*c, "< hi >");
        clients.push_back(std::move(c));
      }
    }
    for (std::size_t i = 1; i < fds.size(); ++i) {
      Client& c = *clients[i - 1];
      if (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) {
        const auto room = c.in.prepare();
        const ssize_t n = ::recv(c.fd, room.data(), room.size(), 0);
        if (n <= 0 && !(n < 0 && (errno == EAGAIN || errno == EINTR))) {
          ::close(c.fd);
          c.fd = -1;
          continue;
        }
        if (n > 0) {
          c.in.commit(static_cast<std::size_t>(n));
          while (auto msg = c.in.next()) handle(c, *msg, buses, clients, frames);
        }
      }
    }
    for (auto& c : clients) {
      if (c->fd < 0 || c->out.empty()) continue;
      const ssize_t n = ::send(c->fd, c->out.data(), c->out.size(), MSG_NOSIGNAL);
      if (n > 0) c->out.erase(0, static_cast<std::size_t>(n));
    }
    std::erase_if(clients, [](const std::unique_ptr<Client>& c) { return c->fd < 0; });
  }
  std::printf("fakecan-hub: summary frames=%llu\n", static_cast<unsigned long long>(frames));
  return 0;
}
