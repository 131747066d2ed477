// Map pictures: known geometry lands on known pixels.
#include <gtest/gtest.h>

#include "core/map_raster.hpp"

namespace sightline::core {
namespace {

int CountColored(RgbImage& image, const Eigen::Vector3i& color) {
  int n = 0;
  for (int v = 0; v < image.height; ++v)
    for (int u = 0; u < image.width; ++u) {
      const uint8_t* p = image.At(u, v);
      n += p[0] == color[0] && p[1] == color[1] && p[2] == color[2];
    }
  return n;
}

Trajectory StraightLine(double length_m, int poses) {
  Trajectory t;
  for (int i = 0; i < poses; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(length_m * i / (poses - 1), 0, 0);  // along world x
    t.push_back({0.1 * i, T});
  }
  return t;
}

TEST(PlotTopDown, DrawsATrajectoryAlongXAsAHorizontalLineOfItsColour) {
  const Eigen::Vector3i blue(30, 80, 220);
  const TriangleMesh no_map;
  RgbImage image = PlotTopDown(no_map, {{StraightLine(2.0, 21), blue, 1.5}}, 400);
  ASSERT_EQ(image.width, 400);
  const int drawn = CountColored(image, blue);
  // 2 m across 352 px (400 minus 24 px margins): a 3 px thick line plus a start dot.
  EXPECT_GT(drawn, 352 * 2);
  EXPECT_LT(drawn, 352 * 5);
  // All of it on a band of rows around one row: x maps to u, and the line does not wander in v.
  int v_min = image.height, v_max = -1;
  for (int v = 0; v < image.height; ++v)
    for (int u = 0; u < image.width; ++u) {
      const uint8_t* p = image.At(u, v);
      if (p[0] == blue[0] && p[1] == blue[1] && p[2] == blue[2]) {
        v_min = std::min(v_min, v);
        v_max = std::max(v_max, v);
      }
    }
  EXPECT_LE(v_max - v_min, 10);  // the start dot is the thickest part
}

TEST(PlotTopDown, ShadesTheFootprintOfMeshVertices) {
  TriangleMesh wall;  // vertices on a line z = 1 m, x in [0, 2]
  for (int i = 0; i <= 200; ++i) wall.vertices.emplace_back(0.01f * i, 0.0f, 1.0f);
  RgbImage image = PlotTopDown(wall, {}, 300);
  int gray = 0;
  for (int v = 0; v < image.height; ++v)
    for (int u = 0; u < image.width; ++u) gray += image.At(u, v)[0] < 255;
  EXPECT_GT(gray, 150);  // the wall's footprint, plus the 1 m scale bar
}

TEST(RenderMesh, AFloorInViewFillsPixelsAndAnEmptyMeshNone) {
  TriangleMesh floor;  // a 4 m square at y = 0 (world up is -y), two triangles
  floor.vertices = {{-2, 0, -2}, {2, 0, -2}, {2, 0, 2}, {-2, 0, 2}};
  floor.triangles = {{0, 1, 2}, {0, 2, 3}};
  RgbImage image = RenderMesh(floor, 320, 240);
  int covered = 0;
  for (int v = 0; v < image.height; ++v)
    for (int u = 0; u < image.width; ++u) covered += image.At(u, v)[0] != 250;
  EXPECT_GT(covered, 320 * 240 / 10);
  EXPECT_LT(covered, 320 * 240);
  RgbImage empty = RenderMesh(TriangleMesh{}, 320, 240);
  int blank = 0;
  for (uint8_t b : empty.rgb) blank += b == 250;
  EXPECT_EQ(blank, 320 * 240 * 3);
}

}  // namespace
}  // namespace sightline::core
