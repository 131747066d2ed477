#pragma once
// The DATASET_DIR [--sensor NAME|FILE] arguments of the peer tools, read as `sightline track`
// reads them: a preset name (tum | 7scenes) or a sensor.json path, else the folder's own.
#include <cstdio>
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
  io::DatasetOpenResult opened = io::OpenDataset(folder, sensor_value ? sensor_value : "");
  if (!opened.ok()) {
    *error = opened.error;
    return std::nullopt;
  }
  for (const std::string& note : opened.notes) std::fprintf(stderr, "%s\n", note.c_str());
  return std::move(opened.reader);
}

}  // namespace sightline::bench
