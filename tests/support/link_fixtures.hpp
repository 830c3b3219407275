#pragma once
// Keys and messages shared by the transport tests, the fuzz seeds and benchmarks.

#include <filesystem>
#include <string>
#include <vector>

#include "proto/datagram.hpp"
#include "proto/shared_key.hpp"
#include "proto/vvs.pb.h"

namespace vvs::test {

// Overwrites the key id field of a datagram (forgeries that reach the MAC check).
inline void set_key_id(std::vector<std::uint8_t>& datagram, std::uint32_t id) {
  proto::store_be(datagram.data() + 4, id, 4);
}

inline proto::SharedKey key_of(std::uint8_t fill) {
  proto::SharedKey::Bytes b{};
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<std::uint8_t>(fill + i);
  return proto::SharedKey(b);
}

// A servo command with every field set, so round trips cover all of them.
inline vvs::v1::Envelope full_command(std::uint64_t seq = 7) {
  vvs::v1::Envelope e;
  auto& c = *e.mutable_command();
  c.set_sequence(seq);
  c.set_send_time_ns(1'700'000'000'123'456'789);
  c.set_capture_time_ns(1'700'000'000'113'456'789);
  c.mutable_delta_position_m()->set_x(0.001);
  c.mutable_delta_position_m()->set_y(-0.002);
  c.mutable_delta_position_m()->set_z(0.0005);
  c.mutable_delta_rotation_rad()->set_x(0.01);
  c.mutable_delta_rotation_rad()->set_y(-0.02);
  c.mutable_delta_rotation_rad()->set_z(0.03);
  c.set_image_cycle_s(0.0101);
  c.mutable_quality()->set_tracking(true);
  c.mutable_quality()->set_residual(0.25);
  c.mutable_quality()->set_iterations(12);
  for (int i = 0; i < 36; ++i) c.mutable_quality()->add_covariance(i % 7 == 0 ? 1e-8 : 1e-10);
  c.set_mode(vvs::v1::COMMAND_MODE_SERVO);
  return e;
}

inline vvs::v1::Envelope full_telemetry() {
  vvs::v1::Envelope e;
  auto& t = *e.mutable_telemetry();
  t.set_sequence(42);
  t.set_time_ns(1'700'000'000'000'000'001);
  t.set_state(vvs::v1::SUPERVISOR_STATE_SERVOING);
  for (int i = 0; i < 7; ++i) {
    t.add_joint_position_rad(0.1 * i);
    t.add_joint_velocity_rad_s(-0.01 * i);
  }
  auto& h = *t.mutable_hand();
  h.mutable_position_m()->set_x(0.5);
  h.mutable_position_m()->set_y(0.1);
  h.mutable_position_m()->set_z(0.4);
  h.mutable_orientation()->set_w(1.0);
  t.set_last_command_sequence(41);
  t.set_last_command_applied_time_ns(1'700'000'000'000'000'000);
  t.mutable_loop()->set_samples(1000);
  t.mutable_loop()->set_median_ns(20'000);
  t.mutable_loop()->set_p99_ns(80'000);
  t.mutable_loop()->set_max_ns(300'000);
  t.mutable_loop()->set_overruns(2);
  auto& f = *t.add_faults();
  f.set_code(vvs::v1::FAULT_CODE_STEP_LIMIT);
  f.set_reason("displacement 25.000 mm above the 20.000 mm per-packet limit");
  f.set_time_ns(5);
  f.set_command_sequence(40);
  *t.mutable_active_fault() = f;
  t.mutable_rejected()->set_bad_mac(3);
  t.mutable_rejected()->set_replayed(4);
  t.set_commands_accepted(41);
  t.set_commands_refused(1);
  t.set_realtime(true);
  return e;
}

// Writes a fresh key file into `dir` (mode 0600) and returns its path.
inline std::filesystem::path write_key(const std::filesystem::path& dir,
                                       const std::string& name = "link.key") {
  const auto p = dir / name;
  proto::SharedKey::generate().save(p);
  return p;
}

inline vvs::v1::Envelope full_heartbeat() {
  vvs::v1::Envelope e;
  auto& h = *e.mutable_heartbeat();
  h.set_time_ns(123);
  h.set_node("vision-server");
  h.set_uptime_ns(456);
  return e;
}

}  // namespace vvs::test
