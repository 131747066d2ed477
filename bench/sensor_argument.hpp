#pragma once
// The --sensor argument of the peer tools, as `sightline track` reads it: a preset name
// (tum | 7scenes) or a sensor.json path.
#include <optional>
#include <string>

#include "io/sensor_file.hpp"

namespace sightline::bench {

// The sensor `value` names; nullopt with *error set when it is neither a preset nor a readable
// sensor file.
inline std::optional<io::SensorDescription> SensorArgument(const std::string& value,
                                                           std::string* error) {
  if (std::optional<io::SensorDescription> preset = io::SensorPreset(value)) return preset;
  const io::SensorLoadResult loaded = io::LoadSensorFile(value);
  if (!loaded.ok()) {
    *error = loaded.error;
    return std::nullopt;
  }
  return loaded.sensor;
}

}  // namespace sightline::bench
