#include <fstream>
#include <sstream>
#include <system_error>

#include <gtest/gtest.h>
#include <sys/stat.h>

#include "common/atomic_file.hpp"
#include "support/temp_dir.hpp"

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(AtomicFile, WritesAndReplacesWithMode) {
  vvs::test::TempDir dir;
  const auto target = dir.path() / "pose.yaml";
  vvs::write_file_atomically(target, "first\n", 0600);
  EXPECT_EQ(slurp(target), "first\n");
  vvs::write_file_atomically(target, "second\n", 0600);
  EXPECT_EQ(slurp(target), "second\n");
  struct stat st {};
  ASSERT_EQ(::stat(target.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  // No temporary file is left behind.
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()),
                          std::filesystem::directory_iterator()),
            1);
}

TEST(AtomicFile, FailureLeavesTheOldFileUntouched) {
  vvs::test::TempDir dir;
  const auto target = dir.path() / "pose.yaml";
  vvs::write_file_atomically(target, "good\n");
  // A folder where the target should be makes the rename fail after the write.
  const auto blocked = dir.path() / "blocked";
  std::filesystem::create_directory(blocked);
  std::filesystem::create_directory(blocked / "x");
  std::ofstream(blocked / "x" / "inside") << "keep";
  EXPECT_THROW(vvs::write_file_atomically(blocked / "x", "new"), std::system_error);
  EXPECT_EQ(slurp(blocked / "x" / "inside"), "keep");
  EXPECT_THROW(vvs::write_file_atomically(dir.path() / "no" / "such" / "dir", "x"),
               std::system_error);
  EXPECT_EQ(slurp(target), "good\n");
}

}  // namespace
