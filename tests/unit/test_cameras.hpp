#pragma once
// A small pinhole camera for unit tests: fx = fy = 0.9 * width, principal point at the centre.
#include "core/camera_model.hpp"

namespace sightline::test {

inline core::CameraModel SmallCamera(int width, int height) {
  core::CameraModel camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = 0.9 * width;
  camera.cx = (width - 1) / 2.0;
  camera.cy = (height - 1) / 2.0;
  return camera;
}

}  // namespace sightline::test
