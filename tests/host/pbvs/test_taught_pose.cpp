// The taught-pose file: round trip, strict reading, and atomicity under a
// writer killed at random moments (the file is always one whole version).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/config_reader.hpp"
#include "host/pbvs/taught_pose.hpp"

namespace vvs::pbvs {
namespace {

struct TempDir {
  std::filesystem::path path;
  TempDir() {
    char tmpl[] = "/tmp/vvs-taught-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

TaughtPose example(double x) {
  TaughtPose t;
  t.object_m = "plug";
  t.object_f = "jack";
  t.f_T_m.translation() = Eigen::Vector3d(x, 0.01, 0.01);
  t.f_T_m.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  t.taught_at = "2026-12-12T13:58:00Z";
  t.left_image = "teach-left.png";
  return t;
}

void write(const std::filesystem::path& f, const std::string& text) {
  std::ofstream(f) << text;
}

TEST(TaughtPose, RoundTripsExactly) {
  TempDir d;
  const auto f = d.path / "task.yaml";
  save_taught_pose(f, example(0.0123456789));
  const TaughtPose t = load_taught_pose(f);
  EXPECT_EQ(t.object_m, "plug");
  EXPECT_EQ(t.object_f, "jack");
  EXPECT_EQ(t.left_image, "teach-left.png");
  EXPECT_EQ(t.right_image, "");
  EXPECT_TRUE(t.f_T_m.isApprox(example(0.0123456789).f_T_m, 1e-12));
}

TEST(TaughtPose, BrokenFilesAreRefusedNamingTheKey) {
  TempDir d;
  const auto f = d.path / "task.yaml";
  const std::string good =
      "version: 1\nobject_m: plug\nobject_f: jack\ntranslation_m: [0.01, 0.01, 0.01]\n"
      "rotation_wxyz: [1, 0, 0, 0]\ntaught_at: now\n";
  write(f, good);
  EXPECT_NO_THROW(load_taught_pose(f));
  const auto refused = [&](const std::string& text, const std::string& key) {
    write(f, text);
    try {
      load_taught_pose(f);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  refused(
      "version: 1\nobject_m: plug\nobject_f: jack\ntranslation_m: [0.01, 0.01, 0.01]\n"
      "rotation_wxyz: [0.9, 0, 0, 0]\ntaught_at: now\n",
      "rotation_wxyz");
  refused(
      "version: 1\nobject_m: plug\nobject_f: jack\ntranslation_m: [.nan, 0.01, 0.01]\n"
      "rotation_wxyz: [1, 0, 0, 0]\ntaught_at: now\n",
      "translation_m");
  refused(
      "version: 1\nobject_m: plug\nobject_f: jack\nrotation_wxyz: [1, 0, 0, 0]\n"
      "taught_at: now\n",
      "translation_m");
  refused(good + "gain: 3\n", "gain");
  refused("version: 2\n" + good.substr(good.find('\n') + 1), "version");
  refused(
      "version: 1\nobject_m: \"\"\nobject_f: jack\ntranslation_m: [0.01, 0.01, 0.01]\n"
      "rotation_wxyz: [1, 0, 0, 0]\ntaught_at: now\n",
      "object_m");
  TaughtPose bad = example(0);
  bad.f_T_m.translation().x() = std::nan("");
  EXPECT_THROW(save_taught_pose(f, bad), std::invalid_argument);
  bad = example(0);
  bad.object_m = "pl\"ug";
  EXPECT_THROW(save_taught_pose(f, bad), std::invalid_argument);
  // What the reader refuses, the writer never writes.
  bad = example(0);
  bad.taught_at.clear();
  EXPECT_THROW(save_taught_pose(f, bad), std::invalid_argument);
  bad = example(0);
  bad.object_f.clear();
  EXPECT_THROW(save_taught_pose(f, bad), std::invalid_argument);
}

TEST(TaughtPose, AWriterKilledMidWriteLeavesOneWholeVersion) {
  TempDir d;
  const auto f = d.path / "task.yaml";
  save_taught_pose(f, example(0.001));
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> delay_us(50, 3000);
  for (int round = 0; round < 20; ++round) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {  // teaches again and again, alternating two poses
      for (int k = 0;; ++k) save_taught_pose(f, example(k % 2 ? 0.002 : 0.003));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    const TaughtPose t = load_taught_pose(f);  // throws on a partial file
    const double x = t.f_T_m.translation().x();
    EXPECT_TRUE(std::abs(x - 0.001) < 1e-12 || std::abs(x - 0.002) < 1e-12 ||
                std::abs(x - 0.003) < 1e-12)
        << x;
  }
  // Only the file itself is left (the writer's temporaries may remain after a
  // kill, but never under the target's name).
  EXPECT_TRUE(std::filesystem::exists(f));
}

}  // namespace
}  // namespace vvs::pbvs
