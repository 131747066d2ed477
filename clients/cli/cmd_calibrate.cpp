// `sightline calibrate CAPTURES_DIR --distance D -o noise.json [--bins N] [--sensor FILE]`: the
// paper's noise-model calibration (§2.2) from captures of a plane perpendicular to the optical
// axis, written as a noise model file (docs/sensor-format.md).
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "core/noise_calibration.hpp"
#include "io/dataset.hpp"
#include "io/sensor_file.hpp"

namespace sightline::cli {
namespace {

constexpr FlagSpec kCalibrateFlags[] = {
    {"distance", "D", "plane distance along the optical axis, metres (required)"},
    {"o", "FILE", "output noise model JSON (required)"},
    {"bins", "N",
     "intensity bins over the observed range, 3..256 (default 16; a noise model takes at most 256 "
     "knots)"},
    {"sensor", "FILE", "sensor.json to read the captures with (default CAPTURES_DIR's)"},
};

void PrintCalibrateUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline calibrate CAPTURES_DIR --distance D -o NOISE.json [--bins N] "
               "[--sensor FILE]\n"
               "Fits sigma(I) and bias(I) (paper §2.2) from N captures (depth + intensity "
               "dataset folder) of a plane\nperpendicular to the optical axis at D metres: "
               "per-pixel temporal statistics, binned by mean intensity,\nsplines through the "
               "bins. Prints the bins and the leave-one-out fit error; writes a noise model\n"
               "file usable as a sensor.json's \"noise\" value.\n\n%s",
               FormatFlagHelp(kCalibrateFlags).c_str());
}

}  // namespace

int RunCalibrate(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kCalibrateFlags);
  if (flags.help) {
    PrintCalibrateUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"calibrate"};
  if (!flags.ok()) return report.Usage(flags.error);
  if (flags.positional.size() != 1)
    return report.Usage("expected one CAPTURES_DIR, got " +
                        std::to_string(flags.positional.size()) + " arguments (see --help)");
  if (!flags.Has("distance")) return report.Usage("--distance D (metres) is required");
  if (!flags.Has("o")) return report.Usage("-o NOISE.json is required");
  const FlagNumber distance = GetDouble(flags, "distance", 0);
  const FlagNumber bins = GetDouble(flags, "bins", 16);
  for (const FlagNumber* n : {&distance, &bins})
    if (!n->ok()) return report.Usage(n->error);
  if (!(distance.value > 0)) return report.Usage("--distance: must be positive (metres)");
  if (bins.value != std::floor(bins.value) || bins.value < 3 || bins.value > 256)
    return report.Usage("--bins: expected an integer in 3..256");
  const std::string& captures_dir = flags.positional[0];
  const std::string& output_path = flags.values.find("o")->second;

  std::optional<io::SensorDescription> sensor;
  if (flags.Has("sensor")) {
    io::SensorLoadResult loaded = io::LoadSensorFile(flags.values.find("sensor")->second);
    if (!loaded.ok()) return report.Failure("--sensor: " + loaded.error);
    sensor = std::move(loaded.sensor);
  }
  io::DatasetOpenResult opened = io::DatasetReader::Open(captures_dir, sensor);
  if (!opened.ok()) return report.Failure(opened.error);
  const io::DatasetReader& reader = *opened.reader;
  if (!reader.HasIntensity())
    return report.Failure(captures_dir +
                          ": the captures have no intensity (no intensity.txt); calibration bins "
                          "pixels by intensity");
  if (reader.FrameCount() < 2)
    return report.Failure(captures_dir + ": need at least 2 captures, got " +
                          std::to_string(reader.FrameCount()));

  std::vector<core::RangeImage> captures;
  captures.reserve(reader.FrameCount());
  for (int i = 0; i < reader.FrameCount(); ++i) {
    io::FrameLoadResult loaded = reader.LoadFrame(i);
    if (!loaded.ok()) return report.Failure(loaded.error + " (nothing written)");
    if (!loaded.image.HasIntensity())
      return report.Failure(captures_dir + ": capture " + std::to_string(i) +
                            " has no matching intensity frame (nothing written)");
    captures.push_back(std::move(loaded.image));
  }

  core::CalibrationConfig config;
  config.num_bins = static_cast<int>(bins.value);
  const core::CalibrationResult result =
      core::CalibrateNoiseModel(captures, distance.value, reader.Sensor().camera, config);
  if (!result.error.empty()) return report.Failure(result.error + " (nothing written)");

  std::printf("calibrate: %zu captures of a plane at %.3f m, %d pixels used, %zu bins\n",
              captures.size(), distance.value, result.pixels_used, result.bins.size());
  std::printf("%12s %8s %10s %10s\n", "intensity", "pixels", "sigma_mm", "bias_mm");
  for (const core::CalibrationBin& bin : result.bins)
    std::printf("%12.2f %8d %10.3f %10.3f\n", bin.intensity, bin.pixels, bin.sigma_m * 1e3,
                bin.bias_m * 1e3);
  std::printf(
      "calibrate: fit error (leave-one-out): sigma %.1f%% rms, %.1f%% max; bias %.3f mm "
      "rms\n",
      100 * result.sigma_rel_rms, 100 * result.sigma_rel_max, result.bias_rms_m * 1e3);
  std::printf("calibrate: valid intensity window [%.2f, %.2f]\n", result.model.min_intensity,
              result.model.max_intensity);

  const std::string error = io::SaveNoiseModelFile(output_path, result.model);
  if (!error.empty()) return report.Failure(error);
  std::printf("calibrate: wrote noise model %s\n", output_path.c_str());
  return kExitOk;
}

}  // namespace sightline::cli
