#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>

#include "io/camera_intrinsics_file.hpp"

namespace sightline::io {
namespace {

TEST(CameraIntrinsics, ReadsSevenScenesMatrix) {
  // camera-intrinsics.txt exactly as 7-Scenes ships it.
  const CameraIntrinsicsLoadResult k = ParseCameraIntrinsics(
      "5.850000000000000000e+02 0.000000000000000000e+00 3.200000000000000000e+02\n"
      "0.000000000000000000e+00 5.850000000000000000e+02 2.400000000000000000e+02\n"
      "0.000000000000000000e+00 0.000000000000000000e+00 1.000000000000000000e+00\n");
  ASSERT_TRUE(k.ok()) << k.error;
  EXPECT_EQ(k.intrinsics.fx, 585);
  EXPECT_EQ(k.intrinsics.fy, 585);
  EXPECT_EQ(k.intrinsics.cx, 320);
  EXPECT_EQ(k.intrinsics.cy, 240);

  // Commas, tabs, CRLF and comments; fx and fy, cx and cy kept apart.
  const CameraIntrinsicsLoadResult tum = ParseCameraIntrinsics(
      "# TUM fr1 depth\r\n517.3, 0, 318.6 # fx 0 cx\r\n0\t516.5\t255.3\r\n0 0 1");
  ASSERT_TRUE(tum.ok()) << tum.error;
  EXPECT_EQ(tum.intrinsics.fx, 517.3);
  EXPECT_EQ(tum.intrinsics.fy, 516.5);
  EXPECT_EQ(tum.intrinsics.cx, 318.6);
  EXPECT_EQ(tum.intrinsics.cy, 255.3);
}

TEST(CameraIntrinsics, RefusesWhatIsNotAPinholeMatrix) {
  const auto error = [](const char* text) { return ParseCameraIntrinsics(text).error; };
  EXPECT_EQ(error(""), "expected a 3x3 camera matrix (9 numbers), found 0");
  EXPECT_EQ(error("585 0 320 0 585 240 0 0"), "expected a 3x3 camera matrix (9 numbers), found 8");
  EXPECT_EQ(error("585 0 320 0 585 240 0 0 1 0"),
            "expected a 3x3 camera matrix (9 numbers), found 10");
  EXPECT_EQ(error("585 0 320 0 fy 240 0 0 1"), "'fy' is not a number");
  EXPECT_EQ(error("585 0 320 0 nan 240 0 0 1"), "'nan' is not a number");
  EXPECT_EQ(error("585 0 320 0 585 inf 0 0 1"), "'inf' is not a number");
  EXPECT_EQ(error("585 0 320 0 1e999 240 0 0 1"), "'1e999' is not a number");
  EXPECT_NE(error("0 0 320 0 585 240 0 0 1").find("focal lengths"), std::string::npos);
  EXPECT_NE(error("585 0 320 0 -585 240 0 0 1").find("focal lengths"), std::string::npos);
  EXPECT_NE(error("585 0.5 320 0 585 240 0 0 1").find("skewed"), std::string::npos);
  EXPECT_NE(error("585 0 320 0 585 240 0 0 2").find("last row"), std::string::npos);
  EXPECT_NE(error("585 0 320 0 585 240 0.1 0 1").find("last row"), std::string::npos);
}

TEST(CameraIntrinsics, FileErrorsNameThePath) {
  char dir_template[] = "/tmp/sightline_intrinsics_XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::filesystem::path dir = dir_template;
  const std::string path = (dir / "camera-intrinsics.txt").string();
  EXPECT_EQ(LoadCameraIntrinsicsFile(path).error, path + ": cannot open for reading");
  std::ofstream(path) << "585 0 320\n0 585 240\n";
  EXPECT_EQ(LoadCameraIntrinsicsFile(path).error,
            path + ": expected a 3x3 camera matrix (9 numbers), found 6");
  std::ofstream(path) << std::string(70 * 1024, ' ') << "585 0 320 0 585 240 0 0 1";
  EXPECT_EQ(LoadCameraIntrinsicsFile(path).error,
            path + ": larger than 64 KiB, not a small matrix");
  std::ofstream(path) << "585 0 320 0 585 240 0 0 1\n";
  const CameraIntrinsicsLoadResult k = LoadCameraIntrinsicsFile(path);
  ASSERT_TRUE(k.ok()) << k.error;
  EXPECT_EQ(k.intrinsics.cy, 240);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace sightline::io
