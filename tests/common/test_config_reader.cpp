#include <gtest/gtest.h>

#include "common/config_reader.hpp"
#include "support/temp_dir.hpp"

namespace {

using vvs::ConfigError;
using vvs::ConfigFile;

// Runs `read` on a parsed document and returns the ConfigError text ("" if none).
template <typename F>
std::string error_of(std::string_view yaml, F read) {
  try {
    auto doc = ConfigFile::parse(yaml, "cell.yaml");
    auto root = doc.root();
    read(root);
    doc.finish();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigReader, ReadsValuesAndDefaults) {
  auto doc = ConfigFile::parse(
      "a: {x: 1.5, n: 7, flag: true, name: left, mode: fast, v: [1, 2, 3]}\n", "cell.yaml");
  auto a = doc.root().section("a");
  EXPECT_DOUBLE_EQ(a.number("x", 0, 2), 1.5);
  EXPECT_EQ(a.integer("n", 0, 10), 7);
  EXPECT_TRUE(a.boolean("flag"));
  EXPECT_EQ(a.text("name"), "left");
  EXPECT_EQ(a.choice("mode", {"slow", "fast"}), "fast");
  EXPECT_EQ((a.numbers<3>("v", 0, 5)), (std::array<double, 3>{1, 2, 3}));
  EXPECT_DOUBLE_EQ(a.number("missing", 0, 1, 0.25), 0.25);
  EXPECT_EQ(a.text("other", "dflt"), "dflt");
  EXPECT_NO_THROW(doc.finish());
}

TEST(ConfigReader, UnknownKeyIsNamedWithItsPath) {
  const auto e = error_of("a: {x: 1, typo: 2}\n",
                          [](vvs::ConfigSection& r) { r.section("a").number("x", 0, 2); });
  EXPECT_EQ(e, "cell.yaml: a.typo: unknown key");
}

TEST(ConfigReader, UnknownSectionIsAnError) {
  const auto e = error_of("a: {x: 1}\nextra: {y: 2}\n",
                          [](vvs::ConfigSection& r) { r.section("a").number("x", 0, 2); });
  EXPECT_EQ(e, "cell.yaml: extra: unknown key");
}

TEST(ConfigReader, OutOfRangeNamesKeyAndRange) {
  const auto e = error_of("net: {port: 70000}\n", [](vvs::ConfigSection& r) {
    r.section("net").integer("port", 1, 65535);
  });
  EXPECT_EQ(e, "cell.yaml: net.port: expected an integer in [1, 65535], got 70000");
}

TEST(ConfigReader, WrongTypesAreErrors) {
  EXPECT_NE(error_of("x: abc\n", [](vvs::ConfigSection& r) { r.number("x", 0, 1); })
                .find("expected a number"),
            std::string::npos);
  EXPECT_NE(error_of("x: 1.5\n", [](vvs::ConfigSection& r) { r.integer("x", 0, 9); })
                .find("expected an integer"),
            std::string::npos);
  EXPECT_NE(error_of("x: .nan\n", [](vvs::ConfigSection& r) { r.number("x", 0, 1); })
                .find("expected a number"),
            std::string::npos);
  EXPECT_NE(error_of("x: .inf\n", [](vvs::ConfigSection& r) { r.number("x", 0, 1e300); })
                .find("expected"),
            std::string::npos);
  EXPECT_NE(
      error_of("x: maybe\n", [](vvs::ConfigSection& r) { r.boolean("x"); }).find("true or false"),
      std::string::npos);
  EXPECT_NE(error_of("x: [1, 2]\n", [](vvs::ConfigSection& r) { r.numbers<3>("x", 0, 9); })
                .find("list of 3"),
            std::string::npos);
  EXPECT_NE(
      error_of("x: 3\n", [](vvs::ConfigSection& r) { r.section("x"); }).find("expected a mapping"),
      std::string::npos);
  EXPECT_EQ(error_of("x: medium\n",
                     [](vvs::ConfigSection& r) {
                       r.choice("x", {"slow", "fast"});
                     }),
            "cell.yaml: x: expected one of {slow, fast}, got 'medium'");
}

TEST(ConfigReader, ListsOfMappingsAreCheckedPerItem) {
  auto doc = ConfigFile::parse("joints: [{d: 1}, {d: 2}]\n", "cell.yaml");
  auto items = doc.root().sections("joints", 2, 2);
  ASSERT_EQ(items.size(), 2u);
  EXPECT_DOUBLE_EQ(items[1].number("d", 0, 5), 2.0);
  EXPECT_EQ(items[1].dotted("d"), "joints[1].d");
  // Item 0 left unread: finish() names its key.
  try {
    doc.finish();
    FAIL() << "unread key accepted";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "cell.yaml: joints[0].d: unknown key");
  }
  EXPECT_EQ(
      error_of("joints: [{d: 1}]\n", [](vvs::ConfigSection& r) { r.sections("joints", 7, 7); }),
      "cell.yaml: joints: expected a list of 7 mappings, got 1 items");
  EXPECT_EQ(error_of("joints: [3]\n", [](vvs::ConfigSection& r) { r.sections("joints", 1, 2); }),
            "cell.yaml: joints[0]: expected a mapping, got '3'");
}

TEST(ConfigReader, QuotedValuesAreStringsNotNumbers) {
  EXPECT_EQ(error_of("x: \"20\"\n", [](vvs::ConfigSection& r) { r.number("x", 0, 99); }),
            "cell.yaml: x: expected a number in [0, 99], got the quoted string \"20\"");
  EXPECT_NE(error_of("x: '7'\n", [](vvs::ConfigSection& r) { r.integer("x", 0, 99); })
                .find("quoted string"),
            std::string::npos);
  EXPECT_NE(
      error_of("x: 'true'\n", [](vvs::ConfigSection& r) { r.boolean("x"); }).find("quoted string"),
      std::string::npos);
  // Strings may be quoted, of course.
  EXPECT_EQ(error_of("x: \"left\"\n", [](vvs::ConfigSection& r) { r.text("x"); }), "");
}

TEST(ConfigReader, IntegersAreDecimal) {
  auto doc = ConfigFile::parse("a: 0700\nb: +5\nc: -3\n", "cell.yaml");
  auto r = doc.root();
  EXPECT_EQ(r.integer("a", 0, 1000), 700);  // not octal 448
  EXPECT_EQ(r.integer("b", 0, 10), 5);
  EXPECT_EQ(r.integer("c", -5, 0), -3);
  EXPECT_NE(error_of("x: 0x10\n", [](vvs::ConfigSection& s) { s.integer("x", 0, 99); })
                .find("expected an integer"),
            std::string::npos);
  EXPECT_NE(
      error_of("x: 99999999999999999999\n", [](vvs::ConfigSection& s) { s.integer("x", 0, 99); })
          .find("expected an integer"),
      std::string::npos);
}

TEST(ConfigReader, OneDocumentOnly) {
  EXPECT_EQ(error_of("a: 1\n---\nb: 2\n", [](vvs::ConfigSection&) {}),
            "cell.yaml: expected one YAML document, found 2");
  EXPECT_EQ(error_of("", [](vvs::ConfigSection&) {}),
            "cell.yaml: expected one YAML document, found 0");
}

TEST(ConfigReader, MissingRequiredKey) {
  EXPECT_EQ(error_of("a: {}\n", [](vvs::ConfigSection& r) { r.section("a").number("x", 0, 1); }),
            "cell.yaml: a.x: missing required key");
}

TEST(ConfigReader, DuplicateKeysAreRefused) {
  EXPECT_EQ(error_of("a: {x: 1, x: 2}\n", [](vvs::ConfigSection&) {}),
            "cell.yaml: a.x: duplicate key");
}

TEST(ConfigReader, BrokenFilesAreRefused) {
  EXPECT_NE(error_of("a: [1, 2\n", [](vvs::ConfigSection&) {}).find("not valid YAML"),
            std::string::npos);
  EXPECT_NE(error_of("- 1\n- 2\n", [](vvs::ConfigSection&) {}).find("expected a YAML mapping"),
            std::string::npos);
  vvs::test::TempDir dir;
  EXPECT_THROW(ConfigFile::load(dir.path() / "absent.yaml"), ConfigError);
}

TEST(ConfigReader, PathsAreRelativeToTheConfigFile) {
  vvs::test::TempDir dir;
  const auto file = dir.write("c.yaml", "key: sub/link.key\nabs: /etc/vvs/k\n");
  auto doc = ConfigFile::load(file);
  auto root = doc.root();
  EXPECT_EQ(root.path("key"), dir.path() / "sub/link.key");
  EXPECT_EQ(root.path("abs"), "/etc/vvs/k");
}

}  // namespace
