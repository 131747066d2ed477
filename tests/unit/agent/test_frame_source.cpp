// The agent's frame sources: the simulated robot run and a replayed dataset folder give the
// right number and size of frames, their sensor, and resume at a frame index bit-identically.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "io/dataset.hpp"
#include "robot_agent/frame_source.hpp"
#include "robot_agent/sim_source.hpp"

namespace sightline::agent {
namespace {

namespace fs = std::filesystem;

SourceOpenResult Open(const std::string& spec, int max_frames = 0, int start_index = 0,
                      std::optional<std::string> sensor = std::nullopt) {
  SourceOptions options;
  options.spec = spec;
  options.max_frames = max_frames;
  options.start_index = start_index;
  options.sensor = sensor;
  return OpenFrameSource(options);
}

TEST(FrameSource, SimIsThePapersRobotRun) {
  SourceOpenResult opened = Open("sim");
  ASSERT_TRUE(opened.ok()) << opened.error;
  FrameSource& source = *opened.source;
  EXPECT_EQ(source.FrameCount(), 150);
  EXPECT_EQ(source.NativeRateHz(), 3.0);
  EXPECT_EQ(source.Sensor().camera.width, 64);
  EXPECT_EQ(source.Sensor().camera.height, 64);
  EXPECT_EQ(source.Sensor().noise.kind, core::NoiseKind::kIntensity);
  int frames = 0;
  int64_t previous_ns = -1;
  while (true) {
    SourceFrame frame = source.Next();
    ASSERT_EQ(frame.error, "");
    if (!frame.image) break;
    EXPECT_EQ(frame.image->width, 64);
    EXPECT_EQ(frame.image->height, 64);
    EXPECT_TRUE(frame.image->HasIntensity());
    // The room is in view throughout; close walls and dark corners cost part of some frames.
    EXPECT_GT(frame.image->ValidCount(), 64 * 64 / 5) << "frame " << frames;
    EXPECT_GT(frame.image->t_capture_ns, previous_ns);
    previous_ns = frame.image->t_capture_ns;
    ++frames;
  }
  EXPECT_EQ(frames, 150);
  // 150 frames at 3 Hz from t = 0: the last is at 149 / 3 s.
  EXPECT_EQ(previous_ns, std::llround(149 / 3.0 * 1e9));
}

TEST(FrameSource, SimHonoursFramesAndResumesBitIdentically) {
  SourceOpenResult whole = Open("sim", /*max_frames=*/6);
  ASSERT_TRUE(whole.ok());
  std::vector<core::RangeImage> frames;
  for (SourceFrame f = whole.source->Next(); f.image; f = whole.source->Next())
    frames.push_back(*f.image);
  ASSERT_EQ(frames.size(), 6u);

  SourceOpenResult resumed = Open("sim", /*max_frames=*/6, /*start_index=*/4);
  ASSERT_TRUE(resumed.ok());
  EXPECT_EQ(resumed.source->NextIndex(), 4);
  for (int i = 4; i < 6; ++i) {
    const SourceFrame f = resumed.source->Next();
    ASSERT_TRUE(f.image);
    EXPECT_EQ(f.image->t_capture_ns, frames[i].t_capture_ns);
    ASSERT_EQ(f.image->range_m.size(), frames[i].range_m.size());
    for (size_t p = 0; p < f.image->range_m.size(); ++p) {
      const float a = f.image->range_m[p], b = frames[i].range_m[p];
      ASSERT_TRUE((std::isnan(a) && std::isnan(b)) || a == b) << "frame " << i << " pixel " << p;
    }
  }
  EXPECT_FALSE(resumed.source->Next().image);
}

class ReplaySourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char dir_template[] = "/tmp/sightline_replay_XXXXXX";
    ASSERT_NE(mkdtemp(dir_template), nullptr);
    dir_ = dir_template;
    // Five simulated frames written as a dataset folder, as `sightline simulate` does.
    SourceOpenResult sim = Open("sim", /*max_frames=*/5);
    ASSERT_TRUE(sim.ok());
    io::SensorDescription sensor = sim.source->Sensor();
    sensor.depth_scale = 5000;
    sensor.intensity_scale = 100;
    io::DatasetCreateResult created = io::DatasetWriter::Create((dir_ / "run").string(), sensor);
    ASSERT_TRUE(created.ok()) << created.error;
    for (SourceFrame f = sim.source->Next(); f.image; f = sim.source->Next()) {
      f.image->t_capture_ns += 1'700'000'000'000'000'000;  // a plausible capture clock
      ASSERT_EQ(created.writer->WriteFrame(*f.image), "");
    }
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(ReplaySourceTest, GivesEveryFrameOfTheFolder) {
  SourceOpenResult opened = Open("replay:" + (dir_ / "run").string());
  ASSERT_TRUE(opened.ok()) << opened.error;
  FrameSource& source = *opened.source;
  EXPECT_EQ(source.FrameCount(), 5);
  EXPECT_EQ(source.Sensor().name, "dp200-sim");
  EXPECT_EQ(source.Sensor().noise.kind, core::NoiseKind::kIntensity);
  EXPECT_NEAR(source.NativeRateHz(), 3.0, 1e-3);
  int frames = 0;
  for (SourceFrame f = source.Next(); f.image; f = source.Next()) {
    EXPECT_EQ(f.image->width, 64);
    EXPECT_EQ(f.image->height, 64);
    EXPECT_TRUE(f.image->HasIntensity());
    EXPECT_GT(f.image->ValidCount(), 64 * 64 / 2);
    ++frames;
  }
  EXPECT_EQ(frames, 5);
  SourceOpenResult limited = Open("replay:" + (dir_ / "run").string(), 3, 1);
  ASSERT_TRUE(limited.ok());
  EXPECT_EQ(limited.source->FrameCount(), 3);
  EXPECT_EQ(limited.source->NextIndex(), 1);
}

TEST_F(ReplaySourceTest, SkipsAFrameThatCannotBeRead) {
  const fs::path run = dir_ / "run";
  std::vector<fs::path> pngs;
  for (const auto& entry : fs::directory_iterator(run / "depth")) pngs.push_back(entry.path());
  std::sort(pngs.begin(), pngs.end());
  ASSERT_EQ(pngs.size(), 5u);
  fs::resize_file(pngs[2], 100);  // truncated
  fs::resize_file(pngs[4], 0);    // empty, the last one
  SourceOpenResult opened = Open("replay:" + run.string());
  ASSERT_TRUE(opened.ok()) << opened.error;
  FrameSource& source = *opened.source;
  std::vector<int64_t> stamps;
  std::vector<std::string> skipped;
  for (int call = 0; call < 5; ++call) {
    SourceFrame f = source.Next();
    EXPECT_EQ(f.error, "");
    skipped.insert(skipped.end(), f.skipped.begin(), f.skipped.end());
    if (!f.image) break;
    stamps.push_back(f.image->t_capture_ns);
  }
  EXPECT_EQ(stamps.size(), 3u);  // frames 0, 1 and 3
  EXPECT_EQ(source.NextIndex(), 5);
  ASSERT_EQ(skipped.size(), 2u);
  EXPECT_EQ(skipped[0].rfind("frame 2: " + pngs[2].string() + ": ", 0), 0u) << skipped[0];
  EXPECT_EQ(skipped[1].rfind("frame 4: " + pngs[4].string() + ": ", 0), 0u) << skipped[1];
  EXPECT_FALSE(source.Next().image);
}

TEST_F(ReplaySourceTest, SensorFlagOverridesSensorJson) {
  SourceOpenResult opened = Open("replay:" + (dir_ / "run").string(), 0, 0, "tum");
  ASSERT_TRUE(opened.ok()) << opened.error;
  EXPECT_EQ(opened.source->Sensor().camera.width, 640);
  EXPECT_EQ(opened.source->Sensor().noise.kind, core::NoiseKind::kDepth);
}

TEST(FrameSource, BadSpecsAreUsageErrors) {
  for (const char* spec : {"usb:12:34", "replay:", "simulator"}) {
    const SourceOpenResult opened = Open(spec);
    EXPECT_FALSE(opened.ok()) << spec;
    EXPECT_TRUE(opened.usage_error) << spec;
  }
  const SourceOpenResult missing = Open("replay:/no/such/folder");
  EXPECT_FALSE(missing.ok());
  EXPECT_FALSE(missing.usage_error) << "a missing folder is a data error";
  EXPECT_TRUE(Open("sim", 0, 0, "tum").usage_error) << "--sensor is for replay only";
}

}  // namespace
}  // namespace sightline::agent
