#include "robot_agent/frame_source.hpp"

#include <utility>

#include "robot_agent/replay_source.hpp"
#include "robot_agent/sim_source.hpp"

namespace sightline::agent {

SourceOpenResult OpenFrameSource(const SourceOptions& options) {
  SourceOpenResult result;
  const auto usage = [&](std::string message) {
    result.error = std::move(message);
    result.usage_error = true;
    return std::move(result);
  };
  if (options.spec == "sim") {
    if (options.sensor) return usage("--sensor applies to --source replay:DIR only");
    result.source = std::make_unique<SimSource>(options.max_frames, options.start_index);
    return result;
  }
  if (options.spec.rfind("replay:", 0) != 0)
    return usage("--source: expected sim or replay:DIR, got '" + options.spec + "'");
  const std::string folder = options.spec.substr(7);
  if (folder.empty()) return usage("--source replay:DIR: the directory is missing");
  std::optional<io::SensorDescription> sensor;
  if (options.sensor) {
    sensor = io::SensorPreset(*options.sensor);
    if (!sensor) {
      io::SensorLoadResult loaded = io::LoadSensorFile(*options.sensor);
      if (!loaded.ok()) {
        result.error = "--sensor: " + loaded.error;
        return result;
      }
      sensor = std::move(loaded.sensor);
    }
  }
  io::DatasetOpenResult opened = io::DatasetReader::Open(folder, sensor);
  if (!opened.ok()) {
    result.error = opened.error;
    return result;
  }
  result.source = std::make_unique<ReplaySource>(std::move(*opened.reader), options.spec,
                                                 options.max_frames, options.start_index);
  return result;
}

}  // namespace sightline::agent
