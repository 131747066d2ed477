#pragma once
// The DATASET_DIR [--sensor NAME|FILE] arguments of the peer tools, read as `sightline track`
// reads them: a preset name (tum | 7scenes) or a sensor.json path, else the folder's own.
#include <optional>
#include <string>

#include "io/dataset.hpp"
#include "io/sensor_file.hpp"

namespace sightline::bench {

// The dataset in `folder`, with the sensor `sensor_value` names (nullptr: the folder's
// sensor.json); nullopt with *error set when either cannot be read.
inline std::optional<io::DatasetReader> OpenDatasetArgument(const std::string& folder,
                                                            const char* sensor_value,
                                                            std::string* error) {
  std::optional<io::SensorDescription> sensor;
  if (sensor_value) {
    sensor = io::SensorPreset(sensor_value);
    if (!sensor) {
      const io::SensorLoadResult loaded = io::LoadSensorFile(sensor_value);
      if (!loaded.ok()) {
        *error = loaded.error;
        return std::nullopt;
      }
      sensor = loaded.sensor;
    }
  }
  io::DatasetOpenResult opened = io::DatasetReader::Open(folder, sensor);
  if (!opened.ok()) {
    *error = opened.error;
    return std::nullopt;
  }
  return std::move(opened.reader);
}

}  // namespace sightline::bench
