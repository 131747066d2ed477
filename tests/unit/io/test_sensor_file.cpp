#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>

#include "io/sensor_file.hpp"

namespace sightline::io {
namespace {

SensorDescription IntensitySensor() {
  SensorDescription sensor;
  sensor.name = "dp200-lab";
  sensor.camera.width = 64;
  sensor.camera.height = 48;
  sensor.camera.fx = 61.5;
  sensor.camera.fy = 61.25;
  sensor.camera.cx = 31.5;
  sensor.camera.cy = 23.5;
  sensor.camera.range_kind = core::RangeKind::kRadial;
  sensor.depth_scale = 4000;
  sensor.intensity_scale = 16;
  sensor.invalid_raw_values = {0, 65535};
  sensor.noise.kind = core::NoiseKind::kIntensity;
  sensor.noise.sigma_of_intensity =
      core::CubicSpline({10, 100, 1000, 4000}, {0.05, 0.012, 0.004, 0.0025});
  sensor.noise.bias_of_intensity = core::CubicSpline({10, 1000, 4000}, {0.01, 0.002, -0.001});
  sensor.noise.min_intensity = 12.5;
  sensor.noise.max_intensity = 3900;
  sensor.noise.min_sigma_m = 2e-4;
  return sensor;
}

void ExpectSameSensor(const SensorDescription& a, const SensorDescription& b) {
  // Exact: JSON numbers are printed shortest-round-trip, so doubles come back bit-identical.
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  EXPECT_EQ(a.camera.fx, b.camera.fx);
  EXPECT_EQ(a.camera.fy, b.camera.fy);
  EXPECT_EQ(a.camera.cx, b.camera.cx);
  EXPECT_EQ(a.camera.cy, b.camera.cy);
  EXPECT_EQ(a.camera.range_kind, b.camera.range_kind);
  EXPECT_EQ(a.depth_scale, b.depth_scale);
  EXPECT_EQ(a.intensity_scale, b.intensity_scale);
  EXPECT_EQ(a.invalid_raw_values, b.invalid_raw_values);
  EXPECT_EQ(a.noise.kind, b.noise.kind);
  EXPECT_EQ(a.noise.sigma_of_intensity.xs(), b.noise.sigma_of_intensity.xs());
  EXPECT_EQ(a.noise.sigma_of_intensity.ys(), b.noise.sigma_of_intensity.ys());
  EXPECT_EQ(a.noise.bias_of_intensity.xs(), b.noise.bias_of_intensity.xs());
  EXPECT_EQ(a.noise.bias_of_intensity.ys(), b.noise.bias_of_intensity.ys());
  EXPECT_EQ(a.noise.min_intensity, b.noise.min_intensity);
  EXPECT_EQ(a.noise.max_intensity, b.noise.max_intensity);
  EXPECT_EQ(a.noise.depth_sigma_a_m, b.noise.depth_sigma_a_m);
  EXPECT_EQ(a.noise.depth_sigma_b_per_m, b.noise.depth_sigma_b_per_m);
  EXPECT_EQ(a.noise.depth_sigma_z0_m, b.noise.depth_sigma_z0_m);
  EXPECT_EQ(a.noise.min_sigma_m, b.noise.min_sigma_m);
}

TEST(SensorFile, IntensitySensorRoundTripsThroughJsonText) {
  const SensorDescription sensor = IntensitySensor();
  const SensorLoadResult back = LoadSensorJson(SaveSensorJson(sensor));
  ASSERT_TRUE(back.ok()) << back.error;
  ExpectSameSensor(back.sensor, sensor);
  // The splines evaluate the same after the trip (they are rebuilt from the knots).
  EXPECT_EQ(back.sensor.noise.Sigma(/*intensity=*/333, /*range_m=*/2), sensor.noise.Sigma(333, 2));
  EXPECT_EQ(back.sensor.noise.Bias(/*intensity=*/333), sensor.noise.Bias(333));
}

TEST(SensorFile, PresetsHaveTheDocumentedValuesAndRoundTrip) {
  const auto tum = SensorPreset("tum");
  ASSERT_TRUE(tum.has_value());
  EXPECT_EQ(tum->camera.fx, 525);
  EXPECT_EQ(tum->camera.fy, 525);
  EXPECT_EQ(tum->camera.cx, 319.5);
  EXPECT_EQ(tum->camera.cy, 239.5);
  EXPECT_EQ(tum->camera.width, 640);
  EXPECT_EQ(tum->camera.height, 480);
  EXPECT_EQ(tum->camera.range_kind, core::RangeKind::kZDepth);
  EXPECT_EQ(tum->depth_scale, 5000);
  EXPECT_EQ(tum->invalid_raw_values, std::vector<uint16_t>{0});
  EXPECT_EQ(tum->noise.kind, core::NoiseKind::kDepth);
  EXPECT_NEAR(tum->noise.Sigma(0, /*range_m=*/2.4), 0.0012 + 0.0019 * 4.0, 1e-15);  // Kinect

  const auto seven = SensorPreset("7scenes");
  ASSERT_TRUE(seven.has_value());
  EXPECT_EQ(seven->camera.fx, 585);
  EXPECT_EQ(seven->camera.cx, 320);
  EXPECT_EQ(seven->camera.cy, 240);
  EXPECT_EQ(seven->depth_scale, 1000);
  EXPECT_EQ(seven->invalid_raw_values, (std::vector<uint16_t>{0, 65535}));
  EXPECT_TRUE(seven->IsInvalidRaw(65535));
  EXPECT_FALSE(seven->IsInvalidRaw(1234));

  EXPECT_FALSE(SensorPreset("kinect2").has_value());
  for (const std::string& name : SensorPresetNames()) {
    const auto preset = SensorPreset(name);
    ASSERT_TRUE(preset.has_value()) << name;
    EXPECT_EQ(ValidateSensor(*preset), "");
    const SensorLoadResult back = LoadSensorJson(SaveSensorJson(*preset));
    ASSERT_TRUE(back.ok()) << back.error;
    ExpectSameSensor(back.sensor, *preset);
  }
}

TEST(SensorFile, OptionalKeysTakeDocumentedDefaults) {
  const SensorLoadResult minimal = LoadSensorJson(R"({
    "camera": {"width": 640, "height": 480, "fx": 585, "fy": 585, "cx": 320, "cy": 240,
               "range_kind": "z_depth"},
    "depth_scale": 1000
  })");
  ASSERT_TRUE(minimal.ok()) << minimal.error;
  EXPECT_EQ(minimal.sensor.intensity_scale, 1);
  EXPECT_EQ(minimal.sensor.invalid_raw_values, std::vector<uint16_t>{0});
  EXPECT_EQ(minimal.sensor.noise.kind, core::NoiseKind::kDepth);
  EXPECT_EQ(minimal.sensor.noise.depth_sigma_a_m, 0.0012);
}

TEST(SensorFile, ErrorsNameTheKey) {
  const std::string camera =
      R"("camera": {"width": 640, "height": 480, "fx": 585, "fy": 585, "cx": 320, "cy": 240, "range_kind": "z_depth"})";
  struct Case {
    std::string json;
    std::string expected;  // substring of the error
  };
  const Case cases[] = {
      {"{" + camera + "}", "missing required key 'depth_scale'"},
      {R"({"depth_scale": 1000})", "missing required key 'camera'"},
      {"{" + camera + R"(, "depth_scale": 1000, "depth_sclae": 5000})", "depth_sclae: unknown key"},
      {R"({"camera": {"width": 640, "height": 480, "fx": 585, "fy": 585, "cx": 320, "cy": 240, "range_kind": "z_depth", "k1": 0.1}, "depth_scale": 1})",
       "camera.k1: unknown key"},
      {R"({"camera": {"width": 640, "height": 480, "fx": -585, "fy": 585, "cx": 320, "cy": 240, "range_kind": "z_depth"}, "depth_scale": 1})",
       "camera.fx: must be positive"},
      {R"({"camera": {"width": 5000, "height": 480, "fx": 585, "fy": 585, "cx": 320, "cy": 240, "range_kind": "z_depth"}, "depth_scale": 1})",
       "camera.width: must be in 1..4096"},
      {R"({"camera": {"width": 0, "height": 480, "fx": 585, "fy": 585, "cx": 320, "cy": 240, "range_kind": "z_depth"}, "depth_scale": 1})",
       "camera.width: must be in 1..4096"},
      {R"({"camera": {"width": 640, "height": 480, "fx": 585, "fy": 585, "cx": 320, "cy": 240}, "depth_scale": 1})",
       "camera: missing required key 'range_kind'"},
      {R"({"camera": {"width": 640, "height": 480, "fx": 585, "fy": 585, "cx": 320, "cy": 240, "range_kind": "zdepth"}, "depth_scale": 1})",
       "camera.range_kind: must be"},
      {R"({"camera": {"width": "640", "height": 480, "fx": 585, "fy": 585, "cx": 320, "cy": 240, "range_kind": "z_depth"}, "depth_scale": 1})",
       "camera.width: expected an integer"},
      {"{" + camera + R"(, "depth_scale": 0})", "depth_scale: must be positive"},
      {"{" + camera + R"(, "depth_scale": 1000, "invalid_raw_values": [0, 70000]})",
       "invalid_raw_values[1]: must be in 0..65535"},
      {"{" + camera +
           R"(, "depth_scale": 1000, "noise": {"kind": "depth", "a_m": 0, "b_per_m": 0.0019, "z0_m": 0.4}})",
       "noise: depth noise model needs a > 0"},
      {"{" + camera +
           R"(, "depth_scale": 1000, "noise": {"kind": "depth", "a_m": 0.001, "z0_m": 0.4}})",
       "noise: missing required key 'b_per_m'"},
      {"{" + camera + R"(, "depth_scale": 1000, "version": 2})", "version: unsupported"},
      {"{" + camera + ", ", "invalid JSON"},
      {"[1, 2]", "expected a JSON object"},
  };
  for (const Case& c : cases) {
    const SensorLoadResult result = LoadSensorJson(c.json);
    EXPECT_FALSE(result.ok()) << c.json;
    EXPECT_NE(result.error.find(c.expected), std::string::npos)
        << "json: " << c.json << "\nerror: " << result.error;
  }
}

TEST(NoiseModelFile, BothKindsRoundTripAndValidate) {
  const core::NoiseModel intensity = IntensitySensor().noise;
  const NoiseModelLoadResult back = LoadNoiseModelJson(SaveNoiseModelJson(intensity));
  ASSERT_TRUE(back.ok()) << back.error;
  EXPECT_EQ(back.noise.kind, core::NoiseKind::kIntensity);
  EXPECT_EQ(back.noise.sigma_of_intensity.ys(), intensity.sigma_of_intensity.ys());
  EXPECT_EQ(back.noise.bias_of_intensity.xs(), intensity.bias_of_intensity.xs());
  EXPECT_EQ(back.noise.max_intensity, intensity.max_intensity);

  core::NoiseModel depth = core::KinectDepthNoise();
  depth.depth_sigma_a_m = 0.002;
  const NoiseModelLoadResult depth_back = LoadNoiseModelJson(SaveNoiseModelJson(depth));
  ASSERT_TRUE(depth_back.ok()) << depth_back.error;
  EXPECT_EQ(depth_back.noise.kind, core::NoiseKind::kDepth);
  EXPECT_EQ(depth_back.noise.depth_sigma_a_m, 0.002);

  // Bias is optional: absent means zero bias.
  const NoiseModelLoadResult no_bias = LoadNoiseModelJson(R"({"kind": "intensity",
      "sigma": {"intensity": [10, 1000], "m": [0.02, 0.003]},
      "min_intensity": 10, "max_intensity": 3000})");
  ASSERT_TRUE(no_bias.ok()) << no_bias.error;
  EXPECT_EQ(no_bias.noise.Bias(500), 0.0);

  const std::pair<const char*, const char*> bad[] = {
      {R"({"kind": "intensity", "sigma": {"intensity": [10, 5], "m": [0.02, 0.003]}, "min_intensity": 1, "max_intensity": 2})",
       "sigma.intensity: knots must strictly increase"},
      {R"({"kind": "intensity", "sigma": {"intensity": [10, 50, 90], "m": [0.02, 0.003]}, "min_intensity": 1, "max_intensity": 2})",
       "same length"},
      {R"({"kind": "intensity", "sigma": {"intensity": [10, 50], "m": [0.02, -0.003]}, "min_intensity": 1, "max_intensity": 2})",
       "sigma(I) knots must be positive"},
      {R"({"kind": "intensity", "sigma": {"intensity": [10, 50], "m": [0.02, 0.003]}, "min_intensity": 5, "max_intensity": 2})",
       "min_intensity must be below"},
      {R"({"kind": "intensity", "sigma": {"intensity": [10, 50], "m": [0.02, 0.003]}, "max_intensity": 2})",
       "missing required key 'min_intensity'"},
      {R"({"kind": "gaussian"})", "kind: must be"},
      {R"({"kind": "depth", "a_m": 0.001, "b_per_m": 0.0019, "z0_m": 0.4, "sigma": {}})",
       "sigma: unknown key"},
  };
  for (const auto& [json, expected] : bad) {
    const NoiseModelLoadResult result = LoadNoiseModelJson(json);
    EXPECT_FALSE(result.ok()) << json;
    EXPECT_NE(result.error.find(expected), std::string::npos)
        << "json: " << json << "\nerror: " << result.error;
  }
}

TEST(SensorFile, FilesRoundTripAndErrorsStartWithThePath) {
  char dir_template[] = "/tmp/sightline_sensor_XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::filesystem::path dir(dir_template);
  const std::string sensor_path = (dir / "sensor.json").string();
  const std::string noise_path = (dir / "noise.json").string();

  ASSERT_EQ(SaveSensorFile(sensor_path, IntensitySensor()), "");
  const SensorLoadResult sensor = LoadSensorFile(sensor_path);
  ASSERT_TRUE(sensor.ok()) << sensor.error;
  ExpectSameSensor(sensor.sensor, IntensitySensor());

  ASSERT_EQ(SaveNoiseModelFile(noise_path, IntensitySensor().noise), "");
  const NoiseModelLoadResult noise = LoadNoiseModelFile(noise_path);
  ASSERT_TRUE(noise.ok()) << noise.error;
  EXPECT_EQ(noise.noise.sigma_of_intensity.xs(), IntensitySensor().noise.sigma_of_intensity.xs());

  const std::string missing = (dir / "missing.json").string();
  EXPECT_EQ(LoadSensorFile(missing).error.rfind(missing + ": cannot open", 0), 0u);
  EXPECT_EQ(LoadNoiseModelFile(missing).error.rfind(missing + ": cannot open", 0), 0u);
  std::ofstream(dir / "bad.json") << R"({"depth_scale": 1000})";
  const std::string bad = (dir / "bad.json").string();
  EXPECT_EQ(LoadSensorFile(bad).error, bad + ": missing required key 'camera'");

  SensorDescription invalid = IntensitySensor();
  invalid.camera.fy = 0;
  EXPECT_NE(SaveSensorFile(sensor_path, invalid).find("focal"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace sightline::io
