#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "io/dataset.hpp"
#include "io/png16.hpp"

namespace sightline::io {
namespace {

namespace fs = std::filesystem;

class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char dir_template[] = "/tmp/sightline_dataset_XXXXXX";
    ASSERT_NE(mkdtemp(dir_template), nullptr);
    dir_ = dir_template;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Folder(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

SensorDescription SmallSensor() {
  SensorDescription sensor;
  sensor.name = "small";
  sensor.camera.width = 8;
  sensor.camera.height = 6;
  sensor.camera.fx = sensor.camera.fy = 8;
  sensor.camera.cx = 3.5;
  sensor.camera.cy = 2.5;
  sensor.depth_scale = 1000;
  sensor.intensity_scale = 4;
  sensor.invalid_raw_values = {0, 65535};
  return sensor;
}

core::RangeImage SyntheticFrame(int index, bool with_intensity) {
  core::RangeImage image(8, 6, with_intensity);
  image.t_capture_ns = 1'500'000'000 + int64_t{33'333'333} * index;
  for (int v = 0; v < 6; ++v)
    for (int u = 0; u < 8; ++u) {
      const int k = image.Index(u, v);
      image.range_m[k] = 0.5f + 0.1234567f * u + 0.37f * v + 0.01f * index;
      if (with_intensity) image.intensity[k] = 10.3f * k + index;
    }
  image.range_m[image.Index(1, 1)] = core::kInvalidRange;
  image.range_m[image.Index(2, 1)] = 70.0f;  // beyond 65.535 m: not representable -> invalid
  image.range_m[image.Index(3, 1)] = -1.0f;  // negative: invalid
  return image;
}

TEST_F(DatasetTest, WriteThenReadRoundTrips) {
  const std::string folder = Folder("synthetic");
  core::Trajectory gt;
  {
    DatasetCreateResult created = DatasetWriter::Create(folder, SmallSensor());
    ASSERT_TRUE(created.ok()) << created.error;
    for (int i = 0; i < 5; ++i) {
      ASSERT_EQ(created.writer->WriteFrame(SyntheticFrame(i, /*with_intensity=*/true)), "");
      gt.push_back({SyntheticFrame(i, false).t_capture_ns * 1e-9,
                    core::MakePose({0.1 * i, 0, 1}, {0, 0.05 * i, 0})});
    }
    ASSERT_EQ(created.writer->WriteGroundTruth(gt), "");
    EXPECT_EQ(created.writer->FramesWritten(), 5);
  }
  const DatasetOpenResult opened = DatasetReader::Open(folder);
  ASSERT_TRUE(opened.ok()) << opened.error;
  const DatasetReader& reader = *opened.reader;
  ASSERT_EQ(reader.FrameCount(), 5);
  EXPECT_TRUE(reader.HasIntensity());
  EXPECT_EQ(reader.Sensor().name, "small");
  EXPECT_EQ(reader.Sensor().depth_scale, 1000);
  ASSERT_TRUE(reader.GroundTruth().has_value());
  ASSERT_EQ(reader.GroundTruth()->size(), 5u);
  EXPECT_LT(
      ((*reader.GroundTruth())[3].T_world_sensor.translation() - gt[3].T_world_sensor.translation())
          .norm(),
      1e-12);  // 15 digits in the file

  for (int i = 0; i < 5; ++i) {
    const core::RangeImage expected = SyntheticFrame(i, /*with_intensity=*/true);
    const FrameLoadResult frame = reader.LoadFrame(i);
    ASSERT_TRUE(frame.ok()) << frame.error;
    EXPECT_EQ(frame.image.t_capture_ns, expected.t_capture_ns);  // exact decimal in depth.txt
    EXPECT_NEAR(reader.TimestampsS()[i], expected.t_capture_ns * 1e-9, 1e-12);
    ASSERT_EQ(frame.image.width, 8);
    ASSERT_EQ(frame.image.height, 6);
    ASSERT_TRUE(frame.image.HasIntensity());
    for (int v = 0; v < 6; ++v)
      for (int u = 0; u < 8; ++u) {
        const int k = expected.Index(u, v);
        if (v == 1 && u >= 1 && u <= 3) {
          EXPECT_TRUE(std::isnan(frame.image.range_m[k])) << u << "," << v;
        } else {
          // Quantised to 1 mm by rounding: at most half a step, plus float rounding.
          EXPECT_NEAR(frame.image.range_m[k], expected.range_m[k], 0.5e-3 + 1e-6) << u << "," << v;
        }
        // Intensity scale 4: quantised to 0.25 units, at most half a step off.
        EXPECT_NEAR(frame.image.intensity[k], expected.intensity[k], 0.125 + 1e-4);
      }
  }
  EXPECT_FALSE(reader.LoadFrame(5).ok());
  EXPECT_FALSE(reader.LoadFrame(-1).ok());
}

TEST_F(DatasetTest, IntensityMatchesNearestStampWithinWindow) {
  const std::string folder = Folder("intensity");
  DatasetCreateResult created = DatasetWriter::Create(folder, SmallSensor());
  ASSERT_TRUE(created.ok()) << created.error;
  for (int i = 0; i < 3; ++i) ASSERT_EQ(created.writer->WriteFrame(SyntheticFrame(i, false)), "");
  // Two intensity frames: one 0.01 s after depth frame 0, one 0.03 s after depth frame 2.
  Image16 raw{8, 6, std::vector<uint16_t>(48, 40)};  // 40 raw = 10 units at scale 4
  fs::create_directories(fs::path(folder) / "intensity");
  ASSERT_EQ(WritePng16(folder + "/intensity/a.png", raw), "");
  ASSERT_EQ(WritePng16(folder + "/intensity/b.png", raw), "");
  std::ofstream(folder + "/intensity.txt") << "# t path\n1.510 intensity/a.png\n"
                                           << "1.5966666 intensity/b.png\n";
  const DatasetOpenResult opened = DatasetReader::Open(folder);
  ASSERT_TRUE(opened.ok()) << opened.error;
  const FrameLoadResult f0 = opened.reader->LoadFrame(0);
  const FrameLoadResult f1 = opened.reader->LoadFrame(1);  // at 1.5333: a is 0.023 s away
  const FrameLoadResult f2 = opened.reader->LoadFrame(2);  // at 1.5667: b is 0.030 s away
  ASSERT_TRUE(f0.ok() && f1.ok() && f2.ok());
  ASSERT_TRUE(f0.image.HasIntensity());
  EXPECT_EQ(f0.image.intensity[17], 10.0f);
  EXPECT_FALSE(f1.image.HasIntensity());
  EXPECT_FALSE(f2.image.HasIntensity());
}

TEST_F(DatasetTest, OpenErrorsAreClear) {
  EXPECT_NE(DatasetReader::Open(Folder("nope")).error.find("no such dataset folder"),
            std::string::npos);

  const std::string empty = Folder("empty");
  fs::create_directories(empty);
  EXPECT_NE(DatasetReader::Open(empty).error.find("sensor.json: missing"), std::string::npos);
  EXPECT_NE(DatasetReader::Open(empty, SmallSensor()).error.find("depth.txt: missing"),
            std::string::npos);

  std::ofstream(empty + "/depth.txt") << "# header\n0.0 depth/0.png\n\nabc depth/1.png\n";
  const std::string bad_stamp = DatasetReader::Open(empty, SmallSensor()).error;
  EXPECT_NE(bad_stamp.find("depth.txt: line 4: bad timestamp 'abc'"), std::string::npos)
      << bad_stamp;

  std::ofstream(empty + "/depth.txt") << "0.0\n";
  EXPECT_NE(DatasetReader::Open(empty, SmallSensor()).error.find("line 1: expected"),
            std::string::npos);

  std::ofstream(empty + "/depth.txt") << "0.0 depth/0.png\n";
  const std::string missing_png = DatasetReader::Open(empty, SmallSensor()).error;
  EXPECT_NE(missing_png.find("depth/0.png does not exist"), std::string::npos) << missing_png;

  fs::create_directories(empty + "/depth");
  ASSERT_EQ(WritePng16(empty + "/depth/0.png", Image16{3, 3, std::vector<uint16_t>(9, 1)}), "");
  const DatasetOpenResult opened = DatasetReader::Open(empty, SmallSensor());
  ASSERT_TRUE(opened.ok()) << opened.error;
  EXPECT_FALSE(opened.reader->GroundTruth().has_value());
  const std::string wrong_size = opened.reader->LoadFrame(0).error;
  EXPECT_NE(wrong_size.find("3x3 but the sensor is 8x6"), std::string::npos) << wrong_size;

  std::ofstream(empty + "/groundtruth.txt") << "0.0 1 2 3\n";
  EXPECT_NE(DatasetReader::Open(empty, SmallSensor()).error.find("groundtruth.txt: line 1"),
            std::string::npos);

  SensorDescription no_zero = SmallSensor();
  no_zero.invalid_raw_values = {65535};
  EXPECT_NE(DatasetWriter::Create(Folder("w"), no_zero).error.find("raw 0"), std::string::npos);
  DatasetCreateResult created = DatasetWriter::Create(Folder("w2"), SmallSensor());
  ASSERT_TRUE(created.ok());
  EXPECT_NE(created.writer->WriteFrame(core::RangeImage(4, 4)).find("but the sensor is 8x6"),
            std::string::npos);
}

TEST_F(DatasetTest, APresetTakesTheFolderCameraIntrinsics) {
  const std::string folder = Folder("kinect");
  {
    DatasetCreateResult created = DatasetWriter::Create(folder, SmallSensor());
    ASSERT_TRUE(created.ok()) << created.error;
    ASSERT_EQ(created.writer->WriteFrame(SyntheticFrame(0, false)), "");
  }
  // Without camera-intrinsics.txt the preset's 640x480 camera meets 8x6 frames.
  const DatasetOpenResult bare = OpenDataset(folder, "tum");
  ASSERT_TRUE(bare.ok()) << bare.error;
  // The folder's own sensor.json (8x6, fx 8) is overridden, and said so.
  const std::string overridden = folder + "/sensor.json describes this folder's camera as " +
                                 "8x6, fx 8, fy 8, cx 3.5, cy 2.5" +
                                 "; --sensor tum overrides it with ";
  ASSERT_EQ(bare.notes.size(), 1u);
  EXPECT_EQ(bare.notes[0], overridden +
                               "640x480, fx 525, fy 525, cx 319.5, cy 239.5 (leave "
                               "--sensor out to use it)");
  EXPECT_NE(bare.reader->LoadFrame(0).error.find("8x6 but the sensor is 640x480"),
            std::string::npos);

  const std::string intrinsics = folder + "/camera-intrinsics.txt";
  std::ofstream(intrinsics) << "7 0 3.25\n0 7.5 2.4\n0 0 1\n";
  const DatasetOpenResult preset = OpenDataset(folder, "tum");
  ASSERT_TRUE(preset.ok()) << preset.error;
  const core::CameraModel& camera = preset.reader->Sensor().camera;
  EXPECT_EQ(camera.width, 8);  // from the first frame
  EXPECT_EQ(camera.height, 6);
  EXPECT_EQ(camera.fx, 7);
  EXPECT_EQ(camera.fy, 7.5);
  EXPECT_EQ(camera.cx, 3.25);
  EXPECT_EQ(camera.cy, 2.4);
  EXPECT_EQ(camera.range_kind, core::RangeKind::kZDepth);  // the rest stays the preset's
  EXPECT_EQ(preset.reader->Sensor().depth_scale, 5000);
  EXPECT_EQ(preset.notes, (std::vector<std::string>{
                              "camera from " + intrinsics +
                                  ": 8x6, fx 7, fy 7.5, cx 3.25, cy 2.4 (instead of the tum "
                                  "preset's 640x480, fx 525, fy 525, cx 319.5, cy 239.5)",
                              overridden + "8x6, fx 7, fy 7.5, cx 3.25, cy 2.4 (leave --sensor "
                                           "out to use it)"}));
  EXPECT_TRUE(preset.reader->LoadFrame(0).ok());
  {
    // A damaged first frame: the size comes from the next one that reads.
    DatasetCreateResult more = DatasetWriter::Create(Folder("damaged"), SmallSensor());
    ASSERT_TRUE(more.ok()) << more.error;
    ASSERT_EQ(more.writer->WriteFrame(SyntheticFrame(0, false)), "");
    ASSERT_EQ(more.writer->WriteFrame(SyntheticFrame(1, false)), "");
    fs::resize_file(Folder("damaged") + "/depth/000000.png", 20);
    fs::copy_file(intrinsics, Folder("damaged") + "/camera-intrinsics.txt");
    const DatasetOpenResult damaged = OpenDataset(Folder("damaged"), "tum");
    ASSERT_TRUE(damaged.ok()) << damaged.error;
    EXPECT_EQ(damaged.reader->Sensor().camera.width, 8);
    fs::resize_file(Folder("damaged") + "/depth/000001.png", 20);
    EXPECT_NE(OpenDataset(Folder("damaged"), "tum").error.find("no frame readable"),
              std::string::npos);
  }

  // A sensor.json describes its camera exactly: the folder's own and one named by --sensor.
  for (const std::string& argument : {std::string(), folder + "/sensor.json"}) {
    const DatasetOpenResult described = OpenDataset(folder, argument);
    ASSERT_TRUE(described.ok()) << described.error;
    EXPECT_EQ(described.reader->Sensor().camera.fx, 8) << argument;
    EXPECT_TRUE(described.notes.empty()) << argument;
  }
  EXPECT_EQ(DatasetReader::Open(folder, SensorPreset("tum")).reader->Sensor().camera.fx, 525);

  // A matrix that cannot be this camera's is refused, naming the file.
  std::ofstream(intrinsics) << "585 0 320\n0 585 240\n0 0 1\n";  // a 640x480 camera's
  EXPECT_EQ(OpenDataset(folder, "7scenes").error,
            intrinsics + ": principal point (320, 240) lies outside the 8x6 frames");
  std::ofstream(intrinsics) << "7 0 3.25 0 7.5 2.4\n";
  EXPECT_EQ(OpenDataset(folder, "7scenes").error,
            intrinsics +
                ": expected a 3x3 camera matrix (9 numbers), found 6 (correct it, remove it, or "
                "describe the camera in a sensor.json)");
  EXPECT_EQ(OpenDataset(folder, folder + "/nope.json").error,
            "--sensor: " + folder + "/nope.json: cannot open for reading");
}

TEST(Dataset, Reads7ScenesRedkitchen) {
  const std::string folder = std::string(SIGHTLINE_SHARED_DATA_DIR) + "/7scenes-redkitchen-300";
  if (!fs::is_directory(folder)) GTEST_SKIP() << "shared data absent: " << folder;
  const DatasetOpenResult opened = OpenDataset(folder, "7scenes");
  ASSERT_TRUE(opened.ok()) << opened.error;
  // Its camera-intrinsics.txt agrees with the preset.
  EXPECT_EQ(opened.notes, std::vector<std::string>{
                              "camera from " + folder +
                              "/camera-intrinsics.txt: 640x480, fx 585, fy 585, cx 320, cy 240 "
                              "(the same as the 7scenes preset's)"});
  const DatasetReader& reader = *opened.reader;
  EXPECT_EQ(reader.FrameCount(), 300);
  EXPECT_FALSE(reader.HasIntensity());
  ASSERT_TRUE(reader.GroundTruth().has_value());
  EXPECT_EQ(reader.GroundTruth()->size(), 300u);
  const FrameLoadResult frame = reader.LoadFrame(0);
  ASSERT_TRUE(frame.ok()) << frame.error;
  EXPECT_EQ(frame.image.width, 640);
  EXPECT_EQ(frame.image.height, 480);
  EXPECT_EQ(frame.image.t_capture_ns, 0);
  const int valid = frame.image.ValidCount();
  EXPECT_GT(valid, 640 * 480 / 2);  // an indoor Kinect frame: most pixels have depth
  for (float r : frame.image.range_m)
    if (std::isfinite(r)) {
      // Kinect v1 working range; 65535 (65.5 m) must have become NaN.
      ASSERT_GE(r, 0.3f);
      ASSERT_LE(r, 5.0f);
    }
  EXPECT_NEAR(reader.TimestampsS()[299], 299.0 / 30, 1e-6);  // depth.txt has 6 decimals
}

}  // namespace
}  // namespace sightline::io
