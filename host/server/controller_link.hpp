#pragma once
// The vision server's side of the link to the servo controller, on two
// threads of its own: a sender that seals and sends queued envelopes in order
// (so estimation never waits on the socket), and a receiver that takes the
// controller's telemetry, keeps the newest, logs it (CSV) and notices faults.
// SecureEndpoint's send and receive paths share only the socket, so one
// thread each may use them at once.
//
// Not real-time: the host side. Construction opens the socket and throws.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "proto/link_config.hpp"
#include "proto/vvs.pb.h"

namespace vvs::server {

struct ControllerStatus {
  bool seen = false;                   // any telemetry yet
  bool faulted = false;                // a fault reported since the last clear_fault()
  std::string fault;                   // its reason, as the controller words it
  std::string newest_fault;            // the newest fault text since enable() (new_fault_text)
  vvs::v1::Telemetry first, latest;    // the first and the newest telemetry
  std::uint64_t telemetry = 0;         // messages received
  std::int64_t last_telemetry_ns = 0;  // monotonic time of the newest
};

// A command the controller reported applied, and its capture-to-motion latency.
struct AppliedCommand {
  std::uint64_t sequence = 0;
  std::int64_t latency_ns = 0;
};

// The fault text `t` carries that `previous` (the telemetry before it; null for
// the first) did not: its last fault event's reason, else, in FAULT, the active
// fault's reason where it changed. Empty: none.
std::string new_fault_text(const vvs::v1::Telemetry& t, const vvs::v1::Telemetry* previous);

// HOLDING, SERVOING or ENABLING: the controller takes commands.
bool enabled_state(vvs::v1::SupervisorState s);

class ControllerLink {
 public:
  // `csv` (empty: none) gets one line per telemetry message. Telemetry that
  // stops for `silence_s` once it has started counts as a fault (the
  // controller died, or the network between went down): the controller sends
  // it at a fixed rate in every state, so silence is never normal.
  ControllerLink(const proto::Link& link, const std::filesystem::path& csv, double silence_s = 0.5);
  ~ControllerLink();
  ControllerLink(const ControllerLink&) = delete;
  ControllerLink& operator=(const ControllerLink&) = delete;

  // Queues a command; the sender stamps send_time_ns just before sealing it.
  void send(const vvs::v1::Envelope& envelope);
  ControllerStatus status() const;
  // Sends `enable` (an ENABLE command) and waits until telemetry reports a command
  // of at least its sequence applied in an enabled state. Returns "" then, else why
  // not: the newest fault text telemetry carried since (a refusal names its reason:
  // drives not ready, arm outside the joint limits), or that it did not report
  // itself enabled within the timeout.
  std::string enable(const vvs::v1::Envelope& enable, double timeout_s);
  // Waits until `done(status)` or the timeout; true if done.
  bool wait(const std::function<bool(const ControllerStatus&)>& done, double timeout_s) const;
  // Forgets a fault reported so far (the one an ENABLE is about to clear).
  void clear_fault();
  std::uint64_t sent() const;
  // Every command telemetry reported newly applied, in order (telemetry may skip some).
  std::vector<AppliedCommand> applied() const;
  void clear_applied();
  // Sends what is queued, then stops both threads (idempotent; the destructor calls it).
  void stop();
  // The receiver's reject counters; call after stop().
  std::string reject_summary() const;

 private:
  void send_loop();
  void receive_loop();
  void log_csv(const vvs::v1::Telemetry& t);

  const proto::Link& link_;
  const std::int64_t silence_ns_;
  std::unique_ptr<proto::SecureEndpoint> endpoint_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::deque<vvs::v1::Envelope> queue_;
  ControllerStatus status_;
  std::uint64_t sent_ = 0;
  std::vector<AppliedCommand> applied_;
  bool stop_ = false;
  std::ofstream csv_;
  std::thread sender_, receiver_;
};

}  // namespace vvs::server
