#include <gtest/gtest.h>
#include <sys/stat.h>

#include "proto/link_config.hpp"
#include "support/link_fixtures.hpp"
#include "support/temp_dir.hpp"

namespace {

// Parses `yaml` as <dir>/c.yaml, with a valid key file beside it unless told.
struct LinkYaml : ::testing::Test {
  vvs::test::TempDir dir;
  std::filesystem::path key = vvs::test::write_key(dir.path(), "k");

  vvs::proto::LinkConfig read(const std::string& yaml) {
    auto doc = vvs::ConfigFile::parse(yaml, dir.path() / "c.yaml");
    auto c = vvs::proto::read_link_config(doc.root().section("link"));
    doc.finish();
    return c;
  }
  std::string error(const std::string& yaml) {
    try {
      read(yaml);
    } catch (const vvs::ConfigError& e) {
      const std::string s = e.what();
      return s.substr(s.find("c.yaml"));
    }
    return "";
  }
};

TEST_F(LinkYaml, ReadsAllKeysWithDefaults) {
  const auto c = read("link: {bind_port: 47001, peer_port: 47002, key_file: k}\n");
  EXPECT_EQ(c.bind_address, "127.0.0.1");  // loopback unless configured
  EXPECT_EQ(c.bind_port, 47001);
  EXPECT_EQ(c.peer_port, 47002);
  EXPECT_EQ(c.key_file, key);
  EXPECT_EQ(c.max_datagram_bytes, 1400u);
}

TEST_F(LinkYaml, DatagramLimitHasARange) {
  EXPECT_EQ(error("link: {bind_port: 1, peer_port: 2, key_file: k, max_datagram_bytes: 70000}\n"),
            "c.yaml: link.max_datagram_bytes: expected an integer in [122, 65507], got 70000");
}

TEST_F(LinkYaml, AddressErrorsNameTheKey) {
  EXPECT_EQ(error("link: {bind_address: no.such.host.invalid, bind_port: 1, peer_port: 2, "
                  "key_file: k}\n")
                .rfind("c.yaml: link.bind_address: cannot resolve address", 0),
            0u);
  EXPECT_EQ(error("link: {bind_address: '::1', bind_port: 1, peer_port: 2, key_file: k}\n")
                .rfind("c.yaml: link.peer_address: is 127.0.0.1:2, another address family", 0),
            0u);
}

TEST_F(LinkYaml, KeyFileErrorsNameTheKey) {
  ASSERT_EQ(::chmod(key.c_str(), 0640), 0);
  const auto e = error("link: {bind_port: 1, peer_port: 2, key_file: k}\n");
  EXPECT_EQ(e.rfind("c.yaml: link.key_file: key file ", 0), 0u) << e;
  EXPECT_NE(e.find("chmod 600"), std::string::npos);
  EXPECT_NE(error("link: {bind_port: 1, peer_port: 2, key_file: missing}\n").find("link.key_file"),
            std::string::npos);
}

TEST_F(LinkYaml, PrepareLoadsAndResolves) {
  const auto link =
      vvs::proto::Link::prepare(read("link: {bind_port: 0, peer_port: 9, key_file: k}\n"));
  EXPECT_EQ(link.key.id(), vvs::proto::SharedKey::load(key).id());
  EXPECT_EQ(link.peer.to_string(), "127.0.0.1:9");
}

}  // namespace
