#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>

#include "core/se3.hpp"
#include "io/dataset.hpp"
#include "io/png16.hpp"
#include "io/seven_scenes_folder.hpp"

namespace sightline::io {
namespace {

namespace fs = std::filesystem;

// A pose as 7-Scenes writes it: four rows of four numbers, scientific notation.
std::string PoseText(const Eigen::Isometry3d& T) {
  std::string text;
  char number[40];
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      std::snprintf(number, sizeof number, "%.18e\t", T.matrix()(r, c));
      text += number;
    }
    text += "\n";
  }
  return text;
}

class SevenScenesFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char dir_template[] = "/tmp/sightline_7scenes_XXXXXX";
    ASSERT_NE(mkdtemp(dir_template), nullptr);
    dir_ = dir_template;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  void Depth(const std::string& name, uint16_t raw) const {
    ASSERT_EQ(WritePng16(Path(name), Image16{8, 6, std::vector<uint16_t>(48, raw)}), "");
  }

  fs::path dir_;
};

TEST(SevenScenesPose, ReadsARowMajorCameraToWorldMatrix) {
  const Eigen::Isometry3d T = core::MakePose({0.25, -1.5, 2}, {0.1, -0.4, 0.3});
  const PoseParseResult pose = ParseSevenScenesPose(PoseText(T));
  ASSERT_TRUE(pose.ok()) << pose.error;
  EXPECT_LT((pose.pose.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(pose.pose.translation().y(), -1.5);  // row-major: the last column is the position
}

TEST(SevenScenesPose, RefusesWhatIsNotAPose) {
  const auto error = [](const std::string& text) { return ParseSevenScenesPose(text).error; };
  EXPECT_EQ(error("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0"),
            "expected a 4x4 pose matrix (16 numbers), found 15");
  EXPECT_EQ(error("1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1"), "the matrix's last row must be 0 0 0 1");
  EXPECT_EQ(error("2 0 0 0 0 2 0 0 0 0 2 0 0 0 0 1"), "the upper-left 3x3 block is not a rotation");
  EXPECT_EQ(error("-1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1"),  // a mirror
            "the upper-left 3x3 block is not a rotation");
  EXPECT_EQ(error("1 0 0 0 0 1 0 0 0 0 1 nan 0 0 0 1"), "'nan' is not a number");
}

TEST_F(SevenScenesFolderTest, IndexesFramesByNumberWithTheirPoses) {
  Depth("frame-000003.depth.png", 3000);
  Depth("frame-000000.depth.png", 1000);
  Depth("frame-000001.depth.png", 2000);
  Depth("frame-000000.color.png", 7);  // colour and other files are not frames
  std::ofstream(Path("README.txt")) << "not a frame\n";
  const Eigen::Isometry3d T0 = core::MakePose({0, 0, 0}, {0, 0, 0});
  const Eigen::Isometry3d T3 = core::MakePose({0.1, 0.2, 0.3}, {0, 0.2, 0});
  std::ofstream(Path("frame-000000.pose.txt")) << PoseText(T0);
  std::ofstream(Path("frame-000003.pose.txt")) << PoseText(T3);  // frame 1 has none

  const SevenScenesIndex index = IndexSevenScenesFolder(dir_.string());
  ASSERT_TRUE(index.ok()) << index.error;
  ASSERT_EQ(index.t_s, (std::vector<double>{0, 1 / 30.0, 3 / 30.0}));
  EXPECT_EQ(index.depth_paths, (std::vector<std::string>{Path("frame-000000.depth.png"),
                                                         Path("frame-000001.depth.png"),
                                                         Path("frame-000003.depth.png")}));
  ASSERT_EQ(index.ground_truth.size(), 2u);
  EXPECT_EQ(index.ground_truth[1].t_s, 3 / 30.0);
  EXPECT_LT((index.ground_truth[1].T_world_sensor.matrix() - T3.matrix()).cwiseAbs().maxCoeff(),
            1e-15);

  // Read as a dataset: the 7scenes preset, the camera from camera-intrinsics.txt.
  std::ofstream(Path("camera-intrinsics.txt")) << "8 0 3.5\n0 8 2.5\n0 0 1\n";
  const DatasetOpenResult opened = OpenDataset(dir_.string(), "7scenes");
  ASSERT_TRUE(opened.ok()) << opened.error;
  ASSERT_EQ(opened.notes.size(), 2u);
  EXPECT_EQ(opened.notes[0], dir_.string() +
                                 ": 3 frames in the 7-Scenes layout (frame-NNNNNN.depth.png, "
                                 "stamped at 30 Hz), 2 poses from their pose.txt");
  const DatasetReader& reader = *opened.reader;
  ASSERT_EQ(reader.FrameCount(), 3);
  ASSERT_TRUE(reader.GroundTruth().has_value());
  EXPECT_EQ(reader.GroundTruth()->size(), 2u);
  const FrameLoadResult frame = reader.LoadFrame(2);
  ASSERT_TRUE(frame.ok()) << frame.error;
  EXPECT_EQ(frame.image.range_m[0], 3.0f);  // frame 3's millimetres
  EXPECT_EQ(frame.image.t_capture_ns, 100'000'000);

  // A groundtruth.txt, when there is one, wins over the pose files.
  std::ofstream(Path("groundtruth.txt")) << "0 0 0 0 0 0 0 1\n";
  EXPECT_EQ(OpenDataset(dir_.string(), "7scenes").reader->GroundTruth()->size(), 1u);
}

TEST_F(SevenScenesFolderTest, ErrorsNameTheFiles) {
  EXPECT_NE(OpenDataset(dir_.string(), "7scenes").error.find("depth.txt: missing"),
            std::string::npos);
  EXPECT_TRUE(IndexSevenScenesFolder(dir_.string()).depth_paths.empty());
  Depth("frame-000001.depth.png", 1000);
  std::ofstream(Path("frame-000001.pose.txt")) << "1 0 0 0\n0 1 0 0\n0 0 1 0\n";
  EXPECT_EQ(IndexSevenScenesFolder(dir_.string()).error,
            Path("frame-000001.pose.txt") + ": expected a 4x4 pose matrix (16 numbers), found 12");
  std::ofstream(Path("frame-000001.pose.txt")) << "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n";
  EXPECT_EQ(OpenDataset(dir_.string(), "7scenes").error,
            Path("frame-000001.pose.txt") + ": the matrix's last row must be 0 0 0 1");
  fs::remove(Path("frame-000001.pose.txt"));
  Depth("frame-1.depth.png", 1000);
  EXPECT_EQ(
      IndexSevenScenesFolder(dir_.string()).error,
      Path("frame-000001.depth.png") + " and " + Path("frame-1.depth.png") + " are both frame 1");
}

}  // namespace
}  // namespace sightline::io
