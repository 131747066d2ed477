// Sensor description and noise model JSON (io/sensor_file): the first byte picks the parser, the
// rest is the JSON text. Checks: what loads is valid (ValidateSensor / NoiseModel::Validate), and
// saving it gives text that loads again and saves to the same text (a fixed point after one
// round).
#include "fuzz/fuzz_support.hpp"
#include "io/sensor_file.hpp"

using namespace sightline;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] % 2 == 0) {
    const io::SensorLoadResult loaded = io::LoadSensorJson(text);
    if (!loaded.ok()) return 0;
    FUZZ_CHECK(io::ValidateSensor(loaded.sensor).empty());
    const std::string saved = io::SaveSensorJson(loaded.sensor);
    const io::SensorLoadResult again = io::LoadSensorJson(saved);
    FUZZ_CHECK(again.ok());
    FUZZ_CHECK(io::SaveSensorJson(again.sensor) == saved);
  } else {
    const io::NoiseModelLoadResult loaded = io::LoadNoiseModelJson(text);
    if (!loaded.ok()) return 0;
    FUZZ_CHECK(loaded.noise.Validate().empty());
    const std::string saved = io::SaveNoiseModelJson(loaded.noise);
    const io::NoiseModelLoadResult again = io::LoadNoiseModelJson(saved);
    FUZZ_CHECK(again.ok());
    FUZZ_CHECK(io::SaveNoiseModelJson(again.noise) == saved);
  }
  return 0;
}
