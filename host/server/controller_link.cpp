#include "host/server/controller_link.hpp"

#include <cmath>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "common/clock.hpp"
#include "proto/link_summary.hpp"

namespace vvs::server {

std::string new_fault_text(const vvs::v1::Telemetry& t, const vvs::v1::Telemetry* previous) {
  for (int i = t.faults_size() - 1; i >= 0; --i)
    if (!t.faults(i).reason().empty()) return t.faults(i).reason();
  if (t.state() != vvs::v1::SUPERVISOR_STATE_FAULT) return {};
  const std::string& active = t.active_fault().reason();
  if (previous && previous->state() == vvs::v1::SUPERVISOR_STATE_FAULT &&
      previous->active_fault().reason() == active)
    return {};
  return active;
}

bool enabled_state(vvs::v1::SupervisorState s) {
  return s == vvs::v1::SUPERVISOR_STATE_HOLDING || s == vvs::v1::SUPERVISOR_STATE_SERVOING ||
         s == vvs::v1::SUPERVISOR_STATE_ENABLING;
}

ControllerLink::ControllerLink(const proto::Link& link, const std::filesystem::path& csv,
                               double silence_s)
    : link_(link),
      silence_ns_(static_cast<std::int64_t>(silence_s * 1e9)),
      endpoint_(link.open(proto::PeerRole::host, proto::PeerRole::controller)) {
  if (!csv.empty()) {
    csv_.open(csv);
    if (!csv_) throw std::runtime_error("cannot write " + csv.string());
    csv_ << "time_ns,sequence,state,last_command_sequence,commands_accepted,commands_refused,"
            "hand_x_mm,hand_y_mm,hand_z_mm,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,q7_deg,"
            "loop_p99_us,capture_to_motion_ms,faults\n";
  }
  sender_ = std::thread([this] { send_loop(); });
  receiver_ = std::thread([this] { receive_loop(); });
}

ControllerLink::~ControllerLink() {
  stop();
}

void ControllerLink::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  if (sender_.joinable()) sender_.join();
  if (receiver_.joinable()) receiver_.join();
}

void ControllerLink::send(const vvs::v1::Envelope& envelope) {
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(envelope);
  }
  changed_.notify_all();
}

void ControllerLink::send_loop() {
  vvs::v1::Envelope env;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping, and everything was sent
      env = std::move(queue_.front());
      queue_.pop_front();
    }
    if (env.has_command()) env.mutable_command()->set_send_time_ns(wall_time_ns());
    bool ok = false;
    try {
      ok = endpoint_->send(env, link_.peer);
    } catch (const std::exception& e) {
      spdlog::error("sending to the controller failed: {}", e.what());
    }
    std::lock_guard lock(mutex_);
    if (ok) ++sent_;
  }
}

void ControllerLink::receive_loop() {
  proto::SecureEndpoint::Received in;
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (stop_) return;
    }
    bool got = false;
    try {
      got = endpoint_->receive(20, in);
    } catch (const std::exception& e) {  // the socket broke: nothing reaches us any more
      std::lock_guard lock(mutex_);
      status_.faulted = true;
      status_.fault = std::string("telemetry link failed: ") + e.what();
      changed_.notify_all();
      return;
    }
    {  // every pass: datagrams that are no (fresh) telemetry do not count as life
      std::lock_guard lock(mutex_);
      const std::int64_t quiet_ns = monotonic_ns() - status_.last_telemetry_ns;
      if (status_.seen && !status_.faulted && quiet_ns > silence_ns_) {
        status_.faulted = true;
        status_.fault = "the controller went silent: no telemetry for " +
                        std::to_string(quiet_ns / 1'000'000) + " ms";
        spdlog::error("{}", status_.fault);
        changed_.notify_all();
      }
    }
    if (!got || !in.envelope.has_telemetry()) continue;
    const auto& t = in.envelope.telemetry();
    std::lock_guard lock(mutex_);
    // Older than the newest is reordered, unless far older: a restarted controller
    // counts from 1 again.
    if (status_.seen && t.sequence() <= status_.latest.sequence() &&
        t.sequence() + 1000 > status_.latest.sequence())
      continue;
    for (const auto& f : t.faults()) {
      spdlog::error("controller fault (command {}): {} ({})", f.command_sequence(), f.reason(),
                    vvs::v1::FaultCode_Name(f.code()));
      status_.faulted = true;
      // The first is the cause: commands refused after it (sent before it was
      // seen here) only say the controller is faulted.
      if (status_.fault.empty()) status_.fault = f.reason();
    }
    if (t.state() == vvs::v1::SUPERVISOR_STATE_FAULT) {
      status_.faulted = true;
      if (status_.fault.empty()) status_.fault = t.active_fault().reason();
    }
    if (std::string text = new_fault_text(t, status_.seen ? &status_.latest : nullptr);
        !text.empty())
      status_.newest_fault = std::move(text);
    if (t.last_command_latency_ns() > 0 &&
        (!status_.seen || t.last_command_sequence() > status_.latest.last_command_sequence()))
      applied_.push_back({t.last_command_sequence(), t.last_command_latency_ns()});
    if (!status_.seen) status_.first = t;
    status_.latest = t;
    status_.seen = true;
    status_.last_telemetry_ns = monotonic_ns();
    ++status_.telemetry;
    log_csv(t);
    changed_.notify_all();
  }
}

void ControllerLink::log_csv(const vvs::v1::Telemetry& t) {
  if (!csv_.is_open()) return;
  const auto& h = t.hand().position_m();
  csv_ << t.time_ns() << ',' << t.sequence() << ',' << vvs::v1::SupervisorState_Name(t.state())
       << ',' << t.last_command_sequence() << ',' << t.commands_accepted() << ','
       << t.commands_refused() << ',' << h.x() * 1e3 << ',' << h.y() * 1e3 << ',' << h.z() * 1e3;
  for (int j = 0; j < 7; ++j)
    csv_ << ',' << (j < t.joint_position_rad_size() ? t.joint_position_rad(j) * 180 / M_PI : 0.0);
  csv_ << ',' << static_cast<double>(t.loop().p99_ns()) * 1e-3 << ','
       << static_cast<double>(t.last_command_latency_ns()) * 1e-6 << ",\"";
  for (int i = 0; i < t.faults_size(); ++i) csv_ << (i ? "; " : "") << t.faults(i).reason();
  csv_ << "\"\n";
}

ControllerStatus ControllerLink::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

bool ControllerLink::wait(const std::function<bool(const ControllerStatus&)>& done,
                          double timeout_s) const {
  std::unique_lock lock(mutex_);
  return changed_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                           [&] { return done(status_); });
}

std::string ControllerLink::enable(const vvs::v1::Envelope& enable, double timeout_s) {
  const std::uint64_t sequence = enable.command().sequence();
  {
    std::lock_guard lock(mutex_);
    status_.newest_fault.clear();  // what telemetry said before is not this ENABLE's answer
  }
  send(enable);
  if (wait(
          [sequence](const ControllerStatus& s) {
            return s.seen && s.latest.last_command_sequence() >= sequence &&
                   enabled_state(s.latest.state());
          },
          timeout_s))
    return {};
  const std::string peer = link_.peer.to_string();
  const std::string why = status().newest_fault;
  if (!why.empty()) return "the controller at " + peer + " did not enable: " + why;
  char text[160];
  std::snprintf(text, sizeof text,
                "the controller at %s did not report itself enabled within %.0f ms", peer.c_str(),
                timeout_s * 1e3);
  return text;
}

void ControllerLink::clear_fault() {
  std::lock_guard lock(mutex_);
  status_.faulted = false;
  status_.fault.clear();
}

void ControllerLink::clear_applied() {
  std::lock_guard lock(mutex_);
  applied_.clear();
}

std::vector<AppliedCommand> ControllerLink::applied() const {
  std::lock_guard lock(mutex_);
  return applied_;
}

std::uint64_t ControllerLink::sent() const {
  std::lock_guard lock(mutex_);
  return sent_;
}

std::string ControllerLink::reject_summary() const {
  return proto::reject_summary(endpoint_->receiver());
}

}  // namespace vvs::server
