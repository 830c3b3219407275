#include <cmath>

#include <gtest/gtest.h>

#include "common/config_reader.hpp"
#include "host/host_config.hpp"
#include "support/link_fixtures.hpp"
#include "support/temp_dir.hpp"

namespace {

TEST(HostConfig, ShippedExampleIsValid) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path());
  const auto copy = dir.path() / "vision-server.yaml";
  std::filesystem::copy_file(VVS_SOURCE_DIR "/bringup/config/vision-server.yaml", copy);
  const auto c = vvs::host::load_host_config(copy);
  ASSERT_TRUE(c.test_stream.has_value());
  EXPECT_GT(c.test_stream->commands, 0);
}

TEST(HostConfig, TestStreamInSIUnits) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path(), "k");
  const auto c = vvs::host::load_host_config(dir.write("host.yaml", R"(
link: {bind_port: 47002, peer_port: 47001, key_file: k}
test_stream: {commands: 5, cycle_ms: 10, jitter_percent: 50, step_mm: [1, 2, 3], step_deg: [0, 0, 1]}
)"));
  ASSERT_TRUE(c.test_stream);
  EXPECT_DOUBLE_EQ(c.test_stream->cycle_s, 0.010);
  EXPECT_DOUBLE_EQ(c.test_stream->jitter, 0.5);
  EXPECT_DOUBLE_EQ(c.test_stream->step_m[2], 0.003);
  EXPECT_NEAR(c.test_stream->step_rad[2], M_PI / 180, 1e-12);
  EXPECT_DOUBLE_EQ(c.test_stream->ack_timeout_s, 2.0);
}

TEST(HostConfig, ErrorsNameKeyAndRange) {
  vvs::test::TempDir dir;
  vvs::test::write_key(dir.path(), "k");
  try {
    vvs::host::load_host_config(dir.write("host.yaml", R"(
link: {bind_port: 47002, peer_port: 47001, key_file: k}
test_stream: {commands: 5, cycle_ms: 10, jitter_percent: 95, step_mm: [1, 2, 3], step_deg: [0, 0, 1]}
)"));
    FAIL() << "accepted 95 % jitter";
  } catch (const vvs::ConfigError& e) {
    const std::string s = e.what();
    EXPECT_NE(s.find("host.yaml: test_stream.jitter_percent: expected a number in [0, 90], got 95"),
              std::string::npos)
        << s;
  }
}

}  // namespace
