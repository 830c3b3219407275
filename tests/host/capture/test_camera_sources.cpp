#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <unistd.h>

#include "host/capture/sequence_source.hpp"
#include "host/capture/shm_source.hpp"
#include "host/capture/video_capture_source.hpp"
#include "host/synth/generator.hpp"
#include "support/temp_dir.hpp"

namespace {

using vvs::capture::ReadStatus;
using vvs::capture::StereoFrame;

// One small synthetic sequence for every test here (rendering is the slow part).
class CameraSources : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new vvs::test::TempDir;
    vvs::render::GlContext gl;
    vvs::synth::GeneratorSpec spec;
    spec.calibration = VVS_SOURCE_DIR "/hw/models/cameras/paper-stereo.yaml";
    spec.parts_dir = VVS_SOURCE_DIR "/hw/models/parts";
    spec.scene = "plug-jack";
    spec.motion = "table2";
    spec.frames = 6;
    spec.fps = 25;
    spec.supersample = 1;
    vvs::synth::write_sequence(gl, spec, seq());
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::filesystem::path seq() { return dir_->path() / "seq"; }
  static const vvs::test::TempDir& dir() { return *dir_; }

  static bool same(const cv::Mat& a, const cv::Mat& b) {
    return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
  }

 private:
  static vvs::test::TempDir* dir_;
};
vvs::test::TempDir* CameraSources::dir_ = nullptr;

TEST_F(CameraSources, SequenceDeliversEveryFrameInOrderThenEnds) {
  vvs::capture::SequenceSource src({seq(), false, 0, 0});
  const vvs::capture::SequenceReader reader(seq());
  StereoFrame f;
  cv::Mat l, r;
  for (int k = 0; k < 6; ++k) {
    ASSERT_EQ(src.read(f, 100), ReadStatus::frame) << k;
    EXPECT_EQ(f.sequence_frame, k);
    EXPECT_EQ(f.index, static_cast<std::uint64_t>(k + 1));
    reader.images(k, l, r);
    EXPECT_TRUE(same(f.left, l) && same(f.right, r)) << "frame " << k;
    EXPECT_EQ(f.left_time_ns, f.right_time_ns) << "one renderer: both cameras at once";
  }
  EXPECT_EQ(src.read(f, 100), ReadStatus::end);
  EXPECT_EQ(src.counters().pairs, 6u);
}

TEST_F(CameraSources, RealtimeSequenceStampsItsOwnFrameTimes) {
  vvs::capture::SequenceSource src({seq(), true, 2, 3});
  StereoFrame f;
  std::vector<std::int64_t> stamps;
  while (src.read(f, 1000) == ReadStatus::frame) stamps.push_back(f.capture_time_ns());
  ASSERT_EQ(stamps.size(), 3u) << "frames 2, 3, 4";
  // The stamps follow the sequence's clock (25 frames/s), whatever the machine did.
  EXPECT_EQ(stamps[1] - stamps[0], 40'000'000);
  EXPECT_EQ(stamps[2] - stamps[1], 40'000'000);
  EXPECT_THROW(vvs::capture::SequenceSource({seq(), true, 6, 0}), vvs::capture::SequenceError);
}

TEST_F(CameraSources, ImagePatternsReadAsRecordedVideo) {
  vvs::capture::VideoSourceOptions o;
  o.left = (seq() / "left" / "%06d.png").string();
  o.right = (seq() / "right" / "%06d.png").string();
  o.width = 640;
  o.height = 480;
  o.fps = 50;
  o.realtime = false;
  EXPECT_FALSE(vvs::capture::is_live_device(o.left));
  vvs::capture::VideoCaptureSource src(o);
  const vvs::capture::SequenceReader reader(seq());
  StereoFrame f;
  cv::Mat l, r;
  std::int64_t first = 0;
  for (int k = 0; k < 6; ++k) {
    ASSERT_EQ(src.read(f, 100), ReadStatus::frame) << k << ": " << src.error();
    reader.images(k, l, r);
    EXPECT_TRUE(same(f.left, l) && same(f.right, r)) << "frame " << k;
    if (k == 0) first = f.capture_time_ns();
    EXPECT_EQ(f.capture_time_ns() - first, k * 20'000'000) << "frame number over fps";
  }
  EXPECT_EQ(src.read(f, 100), ReadStatus::end);
}

TEST_F(CameraSources, AFrameOfTheWrongSizeFailsTheSourceByName) {
  vvs::capture::VideoSourceOptions o;
  o.left = (seq() / "left" / "%06d.png").string();
  o.right = (seq() / "right" / "%06d.png").string();
  o.width = 320;
  o.height = 240;
  o.realtime = false;
  vvs::capture::VideoCaptureSource src(o);
  StereoFrame f;
  EXPECT_EQ(src.read(f, 100), ReadStatus::failed);
  EXPECT_NE(src.error().find("frame is 640x480, the calibration is 320x240"), std::string::npos)
      << src.error();
  EXPECT_EQ(src.read(f, 100), ReadStatus::failed) << "a failed source stays failed";
}

TEST_F(CameraSources, ACameraThatStopsEarlyFailsTheSource) {
  const auto cut = dir().path() / "cut";
  for (const char* cam : {"left", "right"}) std::filesystem::create_directories(cut / cam);
  for (int k = 0; k < 4; ++k) {
    const auto name = vvs::capture::frame_path(seq(), "left", k).filename();
    std::filesystem::copy_file(seq() / "left" / name, cut / "left" / name);
    if (k < 2) std::filesystem::copy_file(seq() / "right" / name, cut / "right" / name);
  }
  vvs::capture::VideoSourceOptions o;
  o.left = (cut / "left" / "%06d.png").string();
  o.right = (cut / "right" / "%06d.png").string();
  o.width = 640;
  o.height = 480;
  o.realtime = false;
  vvs::capture::VideoCaptureSource src(o);
  StereoFrame f;
  EXPECT_EQ(src.read(f, 100), ReadStatus::frame);
  EXPECT_EQ(src.read(f, 100), ReadStatus::frame);
  EXPECT_EQ(src.read(f, 100), ReadStatus::failed);
  EXPECT_NE(src.error().find("the right stream ended at frame 2"), std::string::npos)
      << src.error();
}

TEST_F(CameraSources, RefusesWhatItCannotOpen) {
  vvs::capture::VideoSourceOptions o;
  o.left = (dir().path() / "nothing" / "%06d.png").string();
  o.right = o.left;
  o.width = 640;
  o.height = 480;
  try {
    vvs::capture::VideoCaptureSource src(o);
    FAIL() << "opened a pattern that matches no file";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open camera stream"), std::string::npos)
        << e.what();
  }
  o.right = "0";
  EXPECT_THROW(vvs::capture::VideoCaptureSource{o}, std::runtime_error) << "one live, one recorded";
  EXPECT_TRUE(vvs::capture::is_live_device("2"));
  EXPECT_TRUE(vvs::capture::is_live_device("/dev/video1"));
  EXPECT_FALSE(vvs::capture::is_live_device("left.avi"));
}

}  // namespace

namespace {

using vvs::capture::ReadStatus;
using vvs::capture::StereoFrame;

// The cell simulator's frames: each published pair is delivered once, a
// restarted writer is followed, and a writer that leaves ends the source.
TEST(ShmSource, FollowsItsWriterAndNeverRepeatsAFrame) {
  const std::string name = "/vvs-test-shm-source-" + std::to_string(::getpid());
  vvs::capture::ShmSource src(name, 8, 4);
  StereoFrame f;
  EXPECT_EQ(src.read(f, 10), ReadStatus::timeout) << "no writer yet: the camera is lost";
  std::vector<std::uint8_t> l(32), r(32);
  std::vector<std::uint64_t> seen;
  {
    auto w = vvs::proto::ShmFrameWriter::create(name, 8, 4);
    for (int k = 0; k < 3; ++k) {
      std::fill(l.begin(), l.end(), static_cast<std::uint8_t>(k));
      std::fill(r.begin(), r.end(), static_cast<std::uint8_t>(k + 100));
      w.publish(l.data(), r.data(), 8, 1000 + k, 2000 + k);
      ASSERT_EQ(src.read(f, 500), ReadStatus::frame) << k;
      EXPECT_EQ(f.left.at<std::uint8_t>(3, 7), k);
      EXPECT_EQ(f.right.at<std::uint8_t>(0, 0), k + 100);
      EXPECT_EQ(f.left_time_ns, 1000 + k);
      EXPECT_EQ(f.right_time_ns, 2000 + k);
      seen.push_back(f.index);
    }
    EXPECT_EQ(src.read(f, 10), ReadStatus::timeout) << "nothing new: no repeat";
    // A new writer takes the name over: the source follows it.
    auto w2 = vvs::proto::ShmFrameWriter::create(name, 8, 4);
    w2.publish(l.data(), r.data(), 8, 5000, 5000);
    ReadStatus st = ReadStatus::timeout;
    for (int i = 0; i < 50 && st != ReadStatus::frame; ++i) st = src.read(f, 20);
    ASSERT_EQ(st, ReadStatus::frame);
    EXPECT_EQ(f.left_time_ns, 5000);
  }  // both writers close and leave
  ReadStatus st = ReadStatus::timeout;
  int reads = 0;
  for (; reads < 100 && st == ReadStatus::timeout; ++reads) st = src.read(f, 20);
  EXPECT_EQ(st, ReadStatus::end) << "after " << reads << " reads";
  EXPECT_EQ(src.counters().pairs, 4u);
  EXPECT_EQ(seen, (std::vector<std::uint64_t>{0, 1, 2}));
}

TEST(ShmSource, AWriterOfAnotherSizeFailsTheSource) {
  const std::string name = "/vvs-test-shm-size-" + std::to_string(::getpid());
  auto w = vvs::proto::ShmFrameWriter::create(name, 16, 4);
  vvs::capture::ShmSource src(name, 8, 4);
  StereoFrame f;
  EXPECT_EQ(src.read(f, 10), ReadStatus::failed);
  EXPECT_NE(src.error().find("frames are 16x4, the calibration is 8x4"), std::string::npos)
      << src.error();
}

}  // namespace
