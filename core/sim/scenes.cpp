#include "core/sim/scenes.hpp"

#include <algorithm>
#include <numbers>
#include <random>
#include <vector>

#include "core/se3.hpp"

namespace sightline::core::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kFloorY = kSensorHeightM;
constexpr double kCeilingY = kSensorHeightM - kRoomHeightM;

const Eigen::Vector3d kX = Eigen::Vector3d::UnitX();
const Eigen::Vector3d kY = Eigen::Vector3d::UnitY();
const Eigen::Vector3d kZ = Eigen::Vector3d::UnitZ();

// Rectangle in the plane x = x_m spanning [z0, z1] x [y0, y1] (m).
void AddPlaneX(Scene& scene, double x_m, double z0, double z1, double y0, double y1,
               double albedo) {
  scene.AddRectangle({x_m, 0.5 * (y0 + y1), 0.5 * (z0 + z1)}, kZ, kY, 0.5 * (z1 - z0),
                     0.5 * (y1 - y0), albedo);
}
// Rectangle in the plane z = z_m spanning [x0, x1] x [y0, y1] (m).
void AddPlaneZ(Scene& scene, double z_m, double x0, double x1, double y0, double y1,
               double albedo) {
  scene.AddRectangle({0.5 * (x0 + x1), 0.5 * (y0 + y1), z_m}, kX, kY, 0.5 * (x1 - x0),
                     0.5 * (y1 - y0), albedo);
}
// Rectangle in the plane y = y_m spanning [x0, x1] x [z0, z1] (m).
void AddPlaneY(Scene& scene, double y_m, double x0, double x1, double z0, double z1,
               double albedo) {
  scene.AddRectangle({0.5 * (x0 + x1), y_m, 0.5 * (z0 + z1)}, kX, kZ, 0.5 * (x1 - x0),
                     0.5 * (z1 - z0), albedo);
}
// Box standing on the floor over [x0, x1] x [z0, z1], height_m tall.
void AddFloorBox(Scene& scene, double x0, double x1, double z0, double z1, double height_m,
                 double albedo) {
  scene.AddAlignedBox({x0, kFloorY - height_m, z0}, {x1, kFloorY, z1}, albedo);
}

// Portable uniform jitter in [-half_width, half_width] from the raw 64-bit engine output (the
// standard distributions differ between library implementations; scenes should not).
class Jitter {
 public:
  explicit Jitter(uint64_t seed) : engine_(seed) {}
  double operator()(double half_width) {
    const double unit = static_cast<double>(engine_() >> 11) * 0x1.0p-53;  // [0, 1)
    return (2 * unit - 1) * half_width;
  }

 private:
  std::mt19937_64 engine_;
};

// One corridor wall at x = x_m along z in [z0, z1], with door recesses of `door_width_m`
// centred at `door_centers_z`, set back by `depth_m` away from the corridor (outward_sign = sign
// of x pointing out of the corridor). Doors are 2.0 m tall; the wall above them is a lintel.
void AddCorridorWall(Scene& scene, double x_m, double outward_sign, double z0, double z1,
                     const std::vector<double>& door_centers_z, double albedo) {
  constexpr double kDoorWidthM = 0.9;
  constexpr double kDepthM = 0.15;
  constexpr double kDoorTopY = kFloorY - 2.0;
  constexpr double kDoorAlbedo = 0.45;
  const double x_back = x_m + outward_sign * kDepthM;
  double z = z0;
  for (double center : door_centers_z) {
    const double a = center - 0.5 * kDoorWidthM, b = center + 0.5 * kDoorWidthM;
    AddPlaneX(scene, x_m, z, a, kCeilingY, kFloorY, albedo);          // wall up to the door
    AddPlaneX(scene, x_m, a, b, kCeilingY, kDoorTopY, albedo);        // lintel
    AddPlaneX(scene, x_back, a, b, kDoorTopY, kFloorY, kDoorAlbedo);  // the door itself
    const double xl = std::min(x_m, x_back), xr = std::max(x_m, x_back);
    AddPlaneZ(scene, a, xl, xr, kDoorTopY, kFloorY, albedo);  // jambs
    AddPlaneZ(scene, b, xl, xr, kDoorTopY, kFloorY, albedo);
    AddPlaneY(scene, kDoorTopY, xl, xr, a, b, albedo);  // soffit
    AddPlaneY(scene, kFloorY, xl, xr, a, b, 0.6);       // threshold floor
    z = b;
  }
  AddPlaneX(scene, x_m, z, z1, kCeilingY, kFloorY, albedo);
}

}  // namespace

Scene FurnishedRoom(uint64_t seed) {
  constexpr double kX0 = -2.0, kX1 = 2.0, kZ0 = -1.5, kZ1 = 3.5;
  Scene scene;
  // Shell: bright ceiling and far wall (seen from 2-3.5 m, where light is short), a dark back wall.
  AddPlaneY(scene, kFloorY, kX0, kX1, kZ0, kZ1, 0.7);         // floor
  AddPlaneY(scene, kCeilingY, kX0, kX1, kZ0, kZ1, 0.85);      // ceiling
  AddPlaneZ(scene, kZ1, kX0, kX1, kCeilingY, kFloorY, 0.9);   // far wall
  AddPlaneZ(scene, kZ0, kX0, kX1, kCeilingY, kFloorY, 0.35);  // back wall
  AddPlaneX(scene, kX1, kZ0, kZ1, kCeilingY, kFloorY, 0.7);   // right wall
  AddPlaneX(scene, kX0, kZ0, kZ1, kCeilingY, kFloorY, 0.55);  // left wall

  // Furniture: faces of other orientations than the shell's, so that every view along
  // RobotRunTrajectory() pins all six degrees of freedom (no view of only wall + floor).
  Jitter jitter(seed);
  auto albedo = [&](double nominal) { return nominal + jitter(0.05); };
  double dx = jitter(0.03), dz = jitter(0.03);
  AddFloorBox(scene, -1.3 + dx, -0.1 + dx, 3.1 + dz, 3.45, 1.9, albedo(0.6));  // bookshelf
  dx = jitter(0.03), dz = jitter(0.03);
  AddFloorBox(scene, -1.5 + dx, -0.6 + dx, 1.8 + dz, 2.6 + dz, 0.75, albedo(0.5));  // table
  dx = jitter(0.03), dz = jitter(0.03);
  // Cabinet turned 35 deg off the right wall: its faces give the +x view normals along z too.
  scene.AddBox(MakePose({1.75 + dx, kFloorY - 0.45, 0.55 + dz}, {0, 35 * kDegToRad, 0}),
               {0.22, 0.45, 0.4}, albedo(0.45));
  dx = jitter(0.03), dz = jitter(0.03);
  AddFloorBox(scene, 1.5 + dx, 1.95, 2.4 + dz, 3.45, 1.1, albedo(0.75));  // sideboard
  dx = jitter(0.03), dz = jitter(0.03);
  AddFloorBox(scene, -1.95, -1.5 + dx, -0.6 + dz, 0.6 + dz, 1.4, albedo(0.4));  // wardrobe
  dx = jitter(0.03), dz = jitter(0.03);
  scene.AddCylinder(0.9 + dx, 2.4 + dz, /*radius_m=*/0.2, kCeilingY, kFloorY,
                    albedo(0.8));  // pillar
  dx = jitter(0.03), dz = jitter(0.03);
  scene.AddCylinder(1.7 + dx, 1.55 + dz, /*radius_m=*/0.15, kFloorY - 0.45, kFloorY,
                    albedo(0.4));  // bin
  return scene;
}

Scene Corridor() {
  constexpr double kHalfWidthM = 0.9, kZ0 = -1.0, kZ1 = 19.0;
  Scene scene;
  AddPlaneY(scene, kFloorY, -kHalfWidthM, kHalfWidthM, kZ0, kZ1, 0.6);
  AddPlaneY(scene, kCeilingY, -kHalfWidthM, kHalfWidthM, kZ0, kZ1, 0.85);
  AddPlaneZ(scene, kZ0, -kHalfWidthM, kHalfWidthM, kCeilingY, kFloorY, 0.5);
  AddPlaneZ(scene, kZ1, -kHalfWidthM, kHalfWidthM, kCeilingY, kFloorY, 0.7);
  AddCorridorWall(scene, -kHalfWidthM, -1, kZ0, kZ1, {3.0, 9.0, 15.0}, 0.75);
  AddCorridorWall(scene, kHalfWidthM, 1, kZ0, kZ1, {6.0, 12.0, 17.0}, 0.65);
  // Boxes against the walls (a cabinet, a radiator, a bench) between the doors.
  AddFloorBox(scene, kHalfWidthM - 0.4, kHalfWidthM, 1.5, 2.3, 1.0, 0.5);
  AddFloorBox(scene, -kHalfWidthM, -kHalfWidthM + 0.12, 5.0, 6.2, 0.6, 0.8);
  AddFloorBox(scene, -kHalfWidthM, -kHalfWidthM + 0.45, 11.0, 12.4, 0.45, 0.4);
  AddFloorBox(scene, kHalfWidthM - 0.3, kHalfWidthM, 14.0, 14.6, 1.6, 0.6);
  return scene;
}

Scene FlatWall(double distance_m, double albedo) {
  // 200 m across: far beyond any field of view at distances where light still returns.
  constexpr double kHalfSizeM = 100.0;
  Scene scene;
  scene.AddRectangle({0, 0, distance_m}, kX, kY, kHalfSizeM, kHalfSizeM, albedo);
  return scene;
}

std::optional<Scene> SceneByName(std::string_view name) {
  if (name == "room") return FurnishedRoom();
  if (name == "corridor") return Corridor();
  if (name == "wall") return FlatWall();
  return std::nullopt;
}

}  // namespace sightline::core::sim
