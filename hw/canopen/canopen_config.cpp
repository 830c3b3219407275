#include "hw/canopen/canopen_config.hpp"

#include <cmath>
#include <numbers>
#include <set>
#include <stdexcept>

#include "common/config_reader.hpp"
#include "hw/canopen/bus_load.hpp"

namespace vvs::canopen {

bool interpolation_period_code(double period_s, std::uint8_t& value, std::int8_t& exponent) {
  for (int e = -6; e <= 0; ++e) {
    const double v = period_s / std::pow(10.0, e);
    if (v <= 255 && std::abs(v - std::round(v)) < 1e-6 * std::max(1.0, v)) {
      value = static_cast<std::uint8_t>(std::lround(v));
      exponent = static_cast<std::int8_t>(e);
      return true;
    }
  }
  return false;
}

void CanopenConfig::validate(double control_period_s, const kin::RobotModel& robot,
                             const std::array<drives::JointScaling, kin::kJoints>& scaling) const {
  if (buses.empty()) throw std::invalid_argument("canopen.buses: at least one bus is needed");
  std::array<int, kin::kJoints> seen{};
  for (std::size_t b = 0; b < buses.size(); ++b) {
    const auto& bus = buses[b];
    const std::string at = "canopen.buses[" + std::to_string(b) + "]";
    if (bus.joints.size() != bus.node_ids.size())
      throw std::invalid_argument(at + ": joints and node_ids differ in length");
    std::set<int> ids;
    for (std::size_t k = 0; k < bus.joints.size(); ++k) {
      const int j = bus.joints[k];
      if (j < 0 || j >= kin::kJoints)
        throw std::invalid_argument(at + ".joints: joint " + std::to_string(j + 1) +
                                    " does not exist (1.." + std::to_string(kin::kJoints) + ")");
      ++seen[static_cast<std::size_t>(j)];
      const int n = bus.node_ids[k];
      if (n < 1 || n > 127 || n == master_node_id || !ids.insert(n).second)
        throw std::invalid_argument(at + ".node_ids: node " + std::to_string(n) +
                                    " is out of 1..127, repeated, or the master's own id");
    }
    const BusLoadInput load{bus.bitrate, static_cast<int>(bus.joints.size()), sync_period_s,
                            heartbeat_period_s, 6};
    if (auto msg = check_bus_load(bus.uri, load, max_bus_load); !msg.empty())
      throw std::invalid_argument(msg);
  }
  for (int j = 0; j < kin::kJoints; ++j) {
    if (seen[static_cast<std::size_t>(j)] != 1)
      throw std::invalid_argument("canopen.buses: joint " + std::to_string(j + 1) + " is on " +
                                  std::to_string(seen[static_cast<std::size_t>(j)]) +
                                  " buses; every joint needs exactly one drive");
    const auto& lim = robot.limits[static_cast<std::size_t>(j)];
    const std::string what = "drives.joints[" + std::to_string(j) + "]";
    scaling[static_cast<std::size_t>(j)].validate_range(lim.min_rad, lim.max_rad, what.c_str());
  }
  const double ratio = sync_period_s / control_period_s;
  if (!(ratio >= 1) || std::abs(ratio - std::round(ratio)) > 1e-6)
    throw std::invalid_argument(
        "canopen.sync_period_ms must be a whole multiple of the control "
        "period");
  std::uint8_t v = 0;
  std::int8_t e = 0;
  if (!interpolation_period_code(sync_period_s, v, e))
    throw std::invalid_argument(
        "canopen.sync_period_ms: not expressible as the drives' "
        "interpolation period (a byte times a power of ten seconds)");
  if (heartbeat_period_s * heartbeat_timeout_periods * 1e3 > 65535)
    throw std::invalid_argument(
        "canopen: heartbeat_ms · heartbeat_timeout_periods must be at most "
        "65535 ms (the drives' 16-bit consumer time)");
  if (heartbeat_period_s < sync_period_s)
    throw std::invalid_argument("canopen.heartbeat_ms must not be shorter than the SYNC period");
}

CanopenConfig read_canopen_config(ConfigSection& s) {
  CanopenConfig c;
  c.master_node_id = static_cast<std::uint8_t>(s.integer("master_node_id", 1, 127, 0x7F));
  c.sync_period_s = s.number("sync_period_ms", 0.25, 100, 2.0) / 1e3;
  c.heartbeat_period_s = s.number("heartbeat_ms", 1, 10000, 50) / 1e3;
  c.heartbeat_timeout_periods = s.number("heartbeat_timeout_periods", 1.5, 10, 2.5);
  c.sdo_timeout_s = s.number("sdo_timeout_ms", 1, 10000, 100) / 1e3;
  c.sdo_retries = static_cast<int>(s.integer("sdo_retries", 0, 10, 2));
  c.boot_timeout_s = s.number("boot_timeout_ms", 10, 60000, 3000) / 1e3;
  // At most 4 s: servo-controller waits 5 s for the drives after an ENABLE.
  c.enable_timeout_s = s.number("enable_timeout_ms", 10, 4000, 2000) / 1e3;
  c.pdo_loss_cycles = static_cast<int>(s.integer("pdo_loss_cycles", 1, 1000, 10));
  c.max_bus_load = s.number("max_bus_load", 0.05, 1.0, 0.70);
  c.following_error_rad = s.number("following_error_deg", 0.01, 90, 2.0) * std::numbers::pi / 180;
  for (auto& b : s.sections("buses", 1, 8)) {
    CanopenBusConfig bus;
    bus.uri = b.text("uri");
    bus.bitrate = b.number("bitrate", 10e3, 8e6, 1e6);
    const auto joints = b.integers("joints", 1, kin::kJoints, kin::kJoints);
    for (auto j : joints) bus.joints.push_back(static_cast<int>(j) - 1);
    if (b.has("node_ids")) {
      for (auto n : b.integers("node_ids", 1, 127, kin::kJoints))
        bus.node_ids.push_back(static_cast<std::uint8_t>(n));
    } else {
      for (auto j : joints) bus.node_ids.push_back(static_cast<std::uint8_t>(j));
    }
    c.buses.push_back(std::move(bus));
  }
  return c;
}

}  // namespace vvs::canopen
