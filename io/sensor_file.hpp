#pragma once
// Sensor description files (sensor.json) and stand-alone noise model files: how raw 16-bit
// frames become metres and intensities, and how noisy they are. Format: docs/sensor-format.md.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/camera_model.hpp"
#include "core/noise_model.hpp"

namespace sightline::io {

struct SensorDescription {
  std::string name;            // free text, e.g. "7scenes"; may be empty
  core::CameraModel camera;    // intrinsics (pixels) and range kind
  double depth_scale = 1000;   // raw range units per metre (1000: mm, 5000: TUM)
  double intensity_scale = 1;  // raw intensity units per sensor intensity unit
  std::vector<uint16_t> invalid_raw_values = {0};  // raw range values meaning "no measurement"
  core::NoiseModel noise = core::KinectDepthNoise();

  bool IsInvalidRaw(uint16_t raw) const;
};

// Empty when usable; otherwise the first problem found (focal lengths > 0, size 1..4096,
// finite principal point, scales > 0, NoiseModel::Validate()).
std::string ValidateSensor(const SensorDescription& sensor);

// A value or, when `error` is non-empty, what was wrong (key path included, e.g. "camera.fx").
struct SensorLoadResult {
  SensorDescription sensor;
  std::string error;
  bool ok() const { return error.empty(); }
};
struct NoiseModelLoadResult {
  core::NoiseModel noise;
  std::string error;
  bool ok() const { return error.empty(); }
};

// Sensor JSON text <-> description. Unknown keys, missing required keys, wrong types and
// invalid values are errors. Save emits every key, so a saved file documents itself.
SensorLoadResult LoadSensorJson(std::string_view json_text);
std::string SaveSensorJson(const SensorDescription& sensor);
// The same for a file; error messages start with the path. Save validates first and returns an
// empty string on success.
SensorLoadResult LoadSensorFile(const std::string& path);
std::string SaveSensorFile(const std::string& path, const SensorDescription& sensor);

// Noise model JSON on its own (what `sightline calibrate` writes; the "noise" object of a
// sensor file has the same form).
NoiseModelLoadResult LoadNoiseModelJson(std::string_view json_text);
std::string SaveNoiseModelJson(const core::NoiseModel& noise);
NoiseModelLoadResult LoadNoiseModelFile(const std::string& path);
std::string SaveNoiseModelFile(const std::string& path, const core::NoiseModel& noise);

// Built-in sensors: "tum" (TUM RGB-D Kinect: 525 px, 640x480, 5000/m, invalid 0) and
// "7scenes" (585 px, 640x480, 1000/m, invalid 0 and 65535); both z-depth with Kinect noise.
std::optional<SensorDescription> SensorPreset(std::string_view name);
std::vector<std::string> SensorPresetNames();

}  // namespace sightline::io
