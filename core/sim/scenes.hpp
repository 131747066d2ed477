#pragma once
// Ready-made scenes for the simulated experiments. All in the camera-convention world frame
// (x right, y down, z forward) with the sensor's start pose at identity, kSensorHeightM above the
// floor: the floor is the plane y = +kSensorHeightM, the ceiling y = kSensorHeightM - kRoomHeightM.
#include <cstdint>
#include <optional>
#include <string_view>

#include "core/sim/scene.hpp"

namespace sightline::core::sim {

inline constexpr double kSensorHeightM = 0.40;  // sensor on a small robot
inline constexpr double kRoomHeightM = 2.5;     // floor to ceiling

// A furnished 4 m (x) by 5 m (z) room, x in [-2, 2], z in [-1.5, 3.5]: floor, ceiling and four
// walls of albedo 0.35..0.9, five boxes (bookshelf, table, angled cabinet, sideboard, wardrobe)
// and two cylinders (pillar, bin). The sensor starts 1.5 m from the back wall looking in (+z);
// `seed` only jitters furniture albedo (+-0.05) and placement (+-3 cm). Laid out for
// RobotRunTrajectory(): every view sees surfaces of three independent normal directions within
// ~3 m (where the DP200 still gets light back) and nothing closer than 0.8 m.
Scene FurnishedRoom(uint64_t seed = 7);
// A corridor 1.8 m wide (x in [-0.9, 0.9]) and 20 m long (z in [-1, 19]) with door recesses and
// a few boxes along both walls; the sensor starts on its centre line looking down it (+z).
Scene Corridor();
// One large plane z = distance_m (m) perpendicular to the line of sight, nothing else.
Scene FlatWall(double distance_m = 1.0, double albedo = 0.7);
// "room" | "corridor" | "wall" with default arguments; nullopt for any other name.
std::optional<Scene> SceneByName(std::string_view name);

}  // namespace sightline::core::sim
