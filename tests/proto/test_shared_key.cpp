#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "proto/shared_key.hpp"
#include "support/temp_dir.hpp"

namespace {

using vvs::proto::KeyError;
using vvs::proto::SharedKey;

std::string error_loading(const std::filesystem::path& p) {
  try {
    SharedKey::load(p);
  } catch (const KeyError& e) {
    return e.what();
  }
  return "";
}

TEST(SharedKey, SaveAndLoadRoundTripWithMode0600) {
  vvs::test::TempDir dir;
  const auto file = dir.path() / "link.key";
  const auto key = SharedKey::generate();
  key.save(file);
  struct stat st {};
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const auto loaded = SharedKey::load(file);
  EXPECT_EQ(loaded.bytes(), key.bytes());
  EXPECT_EQ(loaded.id(), key.id());
}

TEST(SharedKey, RefusesFilesOthersCanRead) {
  vvs::test::TempDir dir;
  const auto file = dir.path() / "link.key";
  SharedKey::generate().save(file);
  for (unsigned mode : {0640u, 0604u, 0644u, 0660u, 0602u, 0610u, 0601u, 0620u}) {
    ASSERT_EQ(::chmod(file.c_str(), mode), 0);
    const auto e = error_loading(file);
    EXPECT_NE(e.find("must not be accessible by group or others"), std::string::npos) << e;
    EXPECT_NE(e.find("chmod 600"), std::string::npos) << e;
  }
  ASSERT_EQ(::chmod(file.c_str(), 0400), 0);
  EXPECT_EQ(error_loading(file), "");
}

TEST(SharedKey, RefusesMalformedFiles) {
  vvs::test::TempDir dir;
  auto write = [&](const std::string& name, const std::string& text) {
    const auto p = dir.write(name, text);
    ::chmod(p.c_str(), 0600);
    return p;
  };
  EXPECT_NE(error_loading(write("short", "abcd\n")).find("expected 64 hexadecimal"),
            std::string::npos);
  EXPECT_NE(error_loading(write("nothex", std::string(64, 'z'))).find("expected 64 hexadecimal"),
            std::string::npos);
  EXPECT_NE(error_loading(write("long", std::string(66, 'a'))).find("expected 64 hexadecimal"),
            std::string::npos);
  EXPECT_EQ(error_loading(write("spaced", "  " + std::string(64, 'a') + "\n\n")), "");
  EXPECT_NE(error_loading(dir.path() / "absent").find("cannot be read"), std::string::npos);
  EXPECT_NE(error_loading(dir.path()).find("not a regular file"), std::string::npos);
}

TEST(SharedKey, RefusesLinksForeignOwnersAndHugeFiles) {
  vvs::test::TempDir dir;
  const auto real = dir.path() / "real.key";
  SharedKey::generate().save(real);
  const auto link = dir.path() / "link.key";
  std::filesystem::create_symlink(real, link);
  EXPECT_NE(error_loading(link).find("symbolic link"), std::string::npos);

  if (::geteuid() == 0) {  // only root can give a file away
    ASSERT_EQ(::chown(real.c_str(), 4242, 4242), 0);
    EXPECT_NE(error_loading(real).find("owned by uid 4242"), std::string::npos);
  }
  const auto huge = dir.write("huge.key", std::string(10000, 'a'));
  ::chmod(huge.c_str(), 0600);
  EXPECT_NE(error_loading(huge).find("too large"), std::string::npos);
  const auto bad = dir.write("bad.key", std::string(63, 'a') + "g");
  ::chmod(bad.c_str(), 0600);
  EXPECT_NE(error_loading(bad).find("some not hexadecimal"), std::string::npos);
}

// The key id as docs/protocol.md specifies it, for an independent implementation:
// the first 4 bytes of the 16-byte BLAKE2b of "vvs-key-id" and the 32 key bytes,
// big-endian. (Python: hashlib.blake2b(b"vvs-key-id" + key, digest_size=16).)
TEST(SharedKey, IdIsTheDocumentedDigest) {
  SharedKey::Bytes b{};
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<std::uint8_t>(i);
  EXPECT_EQ(SharedKey(b).id(), 0xa474bb8bu);
}

TEST(SharedKey, IdsNameKeysWithoutRevealingThem) {
  const auto a = SharedKey::generate();
  const auto b = SharedKey::generate();
  EXPECT_NE(a.id(), b.id());
  EXPECT_EQ(a.id(), SharedKey(a.bytes()).id());
}

}  // namespace
