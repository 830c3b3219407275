#include "host/host_config.hpp"

#include <numbers>

#include "common/config_reader.hpp"

namespace vvs::host {

HostConfig load_host_config(const std::filesystem::path& file) {
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  HostConfig c;
  c.link = proto::read_link_config(root.section("link"));
  if (auto s = root.optional_section("test_stream")) {
    TestStreamConfig t;
    t.commands = static_cast<int>(s->integer("commands", 1, 1'000'000));
    t.cycle_s = s->number("cycle_ms", 1.0, 1000.0) * 1e-3;
    t.jitter = s->number("jitter_percent", 0.0, 90.0) / 100.0;
    const auto mm = s->numbers<3>("step_mm", -10.0, 10.0);
    const auto deg = s->numbers<3>("step_deg", -5.0, 5.0);
    for (int i = 0; i < 3; ++i) {
      t.step_m[i] = mm[i] * 1e-3;
      t.step_rad[i] = deg[i] * std::numbers::pi / 180.0;
    }
    t.ack_timeout_s = s->number("ack_timeout_ms", 10.0, 60'000.0, 2000.0) * 1e-3;
    c.test_stream = t;
  }
  c.log_level = root.choice("log_level", {"trace", "debug", "info", "warn", "error"}, "info");
  doc.finish();
  return c;
}

}  // namespace vvs::host
