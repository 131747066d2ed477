// Dataset folders (io::DatasetReader): index files, sensor.json, ground truth and the PNG frames
// they name, written to a scratch folder per input. Input: fuzz::Fields, in this order:
//   flags (bit 0: supply a 8x6 sensor instead of reading sensor.json; bit 1: supply it as a
//   preset, which reads camera-intrinsics.txt), sensor.json, depth.txt, intensity.txt,
//   groundtruth.txt, depth/0.png, depth/1.png, intensity/0.png, camera-intrinsics.txt,
//   frame-000000.depth.png, frame-000000.pose.txt (7-Scenes' layout, read without a depth.txt)
// (an empty field: that file is absent). Checks: an opened dataset has frames with matching
// stamps and a usable camera; every frame that loads has the sensor's size, ranges NaN or
// finite >= 0, and intensity empty or one value per pixel.
#include <cmath>

#include "fuzz/fuzz_support.hpp"
#include "io/dataset.hpp"

using namespace sightline;

namespace {

constexpr const char* kFiles[] = {"sensor.json",
                                  "depth.txt",
                                  "intensity.txt",
                                  "groundtruth.txt",
                                  "depth/0.png",
                                  "depth/1.png",
                                  "intensity/0.png",
                                  io::kCameraIntrinsicsFileName,
                                  "frame-000000.depth.png",
                                  "frame-000000.pose.txt"};

io::SensorDescription SmallSensor() {
  io::SensorDescription sensor = *io::SensorPreset("tum");
  sensor.camera.width = 8;
  sensor.camera.height = 6;
  sensor.camera.cx = 3.5;
  sensor.camera.cy = 2.5;
  return sensor;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fuzz::ScratchDir dir("dataset");
  dir.Clear();
  fuzz::Fields fields(data, size);
  const std::string_view flags = fields.Next();
  for (const char* name : kFiles) {
    const std::string_view bytes = fields.Next();
    if (!bytes.empty()) dir.Write(name, bytes);
  }
  std::optional<io::SensorDescription> sensor;
  if (!flags.empty() && (flags[0] & 1)) sensor = SmallSensor();

  const io::SensorSource source =
      !flags.empty() && (flags[0] & 2) ? io::SensorSource::kPreset : io::SensorSource::kDescription;

  const io::DatasetOpenResult opened = io::DatasetReader::Open(dir.Path(), sensor, source);
  if (!opened.ok()) {
    FUZZ_CHECK(!opened.error.empty() && !opened.reader);
    return 0;
  }
  const io::DatasetReader& reader = *opened.reader;
  FUZZ_CHECK(reader.FrameCount() >= 1);
  FUZZ_CHECK(reader.TimestampsS().size() == static_cast<size_t>(reader.FrameCount()));
  const core::CameraModel& camera = reader.Sensor().camera;
  FUZZ_CHECK(io::ValidateSensor(reader.Sensor()).empty());
  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  for (int i = 0; i < std::min(reader.FrameCount(), 4); ++i) {
    const io::FrameLoadResult frame = reader.LoadFrame(i);
    if (!frame.ok()) continue;
    FUZZ_CHECK(frame.image.width == camera.width && frame.image.height == camera.height);
    FUZZ_CHECK(frame.image.range_m.size() == pixels);
    FUZZ_CHECK(frame.image.intensity.empty() || frame.image.intensity.size() == pixels);
    for (float r : frame.image.range_m) FUZZ_CHECK(std::isnan(r) || (std::isfinite(r) && r >= 0));
  }
  FUZZ_CHECK(!reader.LoadFrame(reader.FrameCount()).ok());  // one past the end is refused
  return 0;
}
