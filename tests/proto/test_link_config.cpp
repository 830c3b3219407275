#include <gtest/gtest.h>

#include "proto/link_config.hpp"
#include "support/temp_dir.hpp"

namespace {

TEST(LinkConfig, ReadsAllKeysWithDefaults) {
  auto doc = vvs::ConfigFile::parse("link: {bind_port: 47001, peer_port: 47002, key_file: k}\n",
                                    "/etc/vvs/c.yaml");
  const auto c = vvs::proto::read_link_config(doc.root().section("link"));
  doc.finish();
  EXPECT_EQ(c.bind_address, "127.0.0.1");  // loopback unless configured
  EXPECT_EQ(c.bind_port, 47001);
  EXPECT_EQ(c.peer_port, 47002);
  EXPECT_EQ(c.key_file, "/etc/vvs/k");
  EXPECT_EQ(c.max_datagram_bytes, 1400u);
}

TEST(LinkConfig, DatagramLimitHasARange) {
  auto doc = vvs::ConfigFile::parse(
      "link: {bind_port: 1, peer_port: 2, key_file: k, max_datagram_bytes: 70000}\n", "c.yaml");
  try {
    vvs::proto::read_link_config(doc.root().section("link"));
    FAIL() << "accepted an oversized limit";
  } catch (const vvs::ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "c.yaml: link.max_datagram_bytes: expected an integer in [122, 65507], got 70000");
  }
}

TEST(LinkConfig, PrepareRefusesALooseKeyFile) {
  vvs::test::TempDir dir;
  const auto key = dir.path() / "k";
  vvs::proto::SharedKey::generate().save(key);
  vvs::proto::LinkConfig c;
  c.bind_port = 0;
  c.peer_port = 9;
  c.key_file = key;
  EXPECT_NO_THROW(vvs::proto::Link::prepare(c));
  std::filesystem::permissions(key, std::filesystem::perms::group_read,
                               std::filesystem::perm_options::add);
  EXPECT_THROW(vvs::proto::Link::prepare(c), vvs::proto::KeyError);
}

}  // namespace
