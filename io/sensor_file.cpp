#include "io/sensor_file.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <sstream>

namespace sightline::io {
namespace {

// ordered_json keeps keys in the order we write them, so saved files read top-down.
using Json = nlohmann::ordered_json;

constexpr int kMaxImageSide = 4096;
constexpr int kFormatVersion = 1;

// Thrown inside this file only, caught at each public entry point and turned into a message.
struct FormatError {
  std::string message;
};

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw FormatError{(path.empty() ? std::string() : path + ": ") + what};
}

std::string Join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

const Json& RequireObject(const Json& j, const std::string& path) {
  if (!j.is_object()) Fail(path, "expected a JSON object");
  return j;
}

// Every key of `object` must be in `allowed`: a typo must not silently fall back to a default.
void RejectUnknownKeys(const Json& object, const std::string& path,
                       std::initializer_list<std::string_view> allowed) {
  for (const auto& [key, value] : object.items()) {
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string list;
      for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      Fail(Join(path, key), "unknown key (allowed: " + list + ")");
    }
  }
}

const Json& Require(const Json& object, const std::string& path, const std::string& key) {
  const auto it = object.find(key);
  if (it == object.end()) Fail(path, "missing required key '" + key + "'");
  return *it;
}

double AsNumber(const Json& j, const std::string& path) {
  if (!j.is_number()) Fail(path, "expected a number");
  return j.get<double>();
}

int AsInt(const Json& j, const std::string& path, int lo, int hi) {
  if (!j.is_number_integer() && !j.is_number_unsigned()) Fail(path, "expected an integer");
  const int64_t v = j.get<int64_t>();
  if (v < lo || v > hi)
    Fail(path, "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " +
                   std::to_string(v));
  return static_cast<int>(v);
}

std::string AsString(const Json& j, const std::string& path) {
  if (!j.is_string()) Fail(path, "expected a string");
  return j.get<std::string>();
}

std::vector<double> AsNumberArray(const Json& j, const std::string& path) {
  if (!j.is_array()) Fail(path, "expected an array of numbers");
  std::vector<double> out;
  for (size_t i = 0; i < j.size(); ++i)
    out.push_back(AsNumber(j[i], path + "[" + std::to_string(i) + "]"));
  return out;
}

double PositiveNumber(const Json& j, const std::string& path) {
  const double v = AsNumber(j, path);
  if (!(v > 0)) Fail(path, "must be positive");
  return v;
}

// A spline object {"intensity": [...], "m": [...]}: knots over intensity, values in metres.
core::CubicSpline SplineFromJson(const Json& j, const std::string& path) {
  RequireObject(j, path);
  RejectUnknownKeys(j, path, {"intensity", "m"});
  const std::vector<double> xs =
      AsNumberArray(Require(j, path, "intensity"), Join(path, "intensity"));
  const std::vector<double> ys = AsNumberArray(Require(j, path, "m"), Join(path, "m"));
  if (xs.size() != ys.size())
    Fail(path, "'intensity' and 'm' must have the same length (" + std::to_string(xs.size()) +
                   " vs " + std::to_string(ys.size()) + ")");
  if (xs.size() < 2) Fail(path, "needs at least 2 knots");
  for (size_t i = 1; i < xs.size(); ++i)
    if (!(xs[i] > xs[i - 1])) Fail(Join(path, "intensity"), "knots must strictly increase");
  return core::CubicSpline(xs, ys);
}

Json SplineToJson(const core::CubicSpline& spline) {
  return Json{{"intensity", spline.xs()}, {"m", spline.ys()}};
}

core::NoiseModel NoiseFromJson(const Json& j, const std::string& path) {
  RequireObject(j, path);
  core::NoiseModel noise;
  const std::string kind = AsString(Require(j, path, "kind"), Join(path, "kind"));
  if (kind == "depth") {
    RejectUnknownKeys(j, path, {"kind", "a_m", "b_per_m", "z0_m", "min_sigma_m"});
    noise.kind = core::NoiseKind::kDepth;
    noise.depth_sigma_a_m = AsNumber(Require(j, path, "a_m"), Join(path, "a_m"));
    noise.depth_sigma_b_per_m = AsNumber(Require(j, path, "b_per_m"), Join(path, "b_per_m"));
    noise.depth_sigma_z0_m = AsNumber(Require(j, path, "z0_m"), Join(path, "z0_m"));
  } else if (kind == "intensity") {
    RejectUnknownKeys(j, path,
                      {"kind", "sigma", "bias", "min_intensity", "max_intensity", "min_sigma_m"});
    noise.kind = core::NoiseKind::kIntensity;
    noise.sigma_of_intensity = SplineFromJson(Require(j, path, "sigma"), Join(path, "sigma"));
    if (j.contains("bias")) noise.bias_of_intensity = SplineFromJson(j["bias"], Join(path, "bias"));
    noise.min_intensity = AsNumber(Require(j, path, "min_intensity"), Join(path, "min_intensity"));
    noise.max_intensity = AsNumber(Require(j, path, "max_intensity"), Join(path, "max_intensity"));
  } else {
    Fail(Join(path, "kind"), "must be \"depth\" or \"intensity\", got \"" + kind + "\"");
  }
  if (j.contains("min_sigma_m"))
    noise.min_sigma_m = AsNumber(j["min_sigma_m"], Join(path, "min_sigma_m"));
  if (const std::string problem = noise.Validate(); !problem.empty()) Fail(path, problem);
  return noise;
}

Json NoiseToJson(const core::NoiseModel& noise) {
  Json j;
  if (noise.kind == core::NoiseKind::kDepth) {
    j["kind"] = "depth";
    j["a_m"] = noise.depth_sigma_a_m;
    j["b_per_m"] = noise.depth_sigma_b_per_m;
    j["z0_m"] = noise.depth_sigma_z0_m;
  } else {
    j["kind"] = "intensity";
    j["sigma"] = SplineToJson(noise.sigma_of_intensity);
    if (noise.bias_of_intensity.IsValid()) j["bias"] = SplineToJson(noise.bias_of_intensity);
    j["min_intensity"] = noise.min_intensity;
    j["max_intensity"] = noise.max_intensity;
  }
  j["min_sigma_m"] = noise.min_sigma_m;
  return j;
}

core::CameraModel CameraFromJson(const Json& j, const std::string& path) {
  RequireObject(j, path);
  RejectUnknownKeys(j, path, {"width", "height", "fx", "fy", "cx", "cy", "range_kind"});
  core::CameraModel camera;
  camera.width = AsInt(Require(j, path, "width"), Join(path, "width"), 1, kMaxImageSide);
  camera.height = AsInt(Require(j, path, "height"), Join(path, "height"), 1, kMaxImageSide);
  camera.fx = PositiveNumber(Require(j, path, "fx"), Join(path, "fx"));
  camera.fy = PositiveNumber(Require(j, path, "fy"), Join(path, "fy"));
  camera.cx = AsNumber(Require(j, path, "cx"), Join(path, "cx"));
  camera.cy = AsNumber(Require(j, path, "cy"), Join(path, "cy"));
  const std::string kind = AsString(Require(j, path, "range_kind"), Join(path, "range_kind"));
  if (kind == "radial") {
    camera.range_kind = core::RangeKind::kRadial;
  } else if (kind == "z_depth") {
    camera.range_kind = core::RangeKind::kZDepth;
  } else {
    Fail(Join(path, "range_kind"), "must be \"radial\" or \"z_depth\", got \"" + kind + "\"");
  }
  return camera;
}

Json CameraToJson(const core::CameraModel& camera) {
  return Json{{"width", camera.width},
              {"height", camera.height},
              {"fx", camera.fx},
              {"fy", camera.fy},
              {"cx", camera.cx},
              {"cy", camera.cy},
              {"range_kind", camera.range_kind == core::RangeKind::kRadial ? "radial" : "z_depth"}};
}

SensorDescription SensorFromJson(const Json& j) {
  RequireObject(j, "");
  RejectUnknownKeys(j, "",
                    {"version", "name", "camera", "depth_scale", "intensity_scale",
                     "invalid_raw_values", "noise"});
  if (j.contains("version") && AsInt(j["version"], "version", 0, 1 << 30) != kFormatVersion)
    Fail("version",
         "unsupported version (this build reads " + std::to_string(kFormatVersion) + ")");
  SensorDescription sensor;
  if (j.contains("name")) sensor.name = AsString(j["name"], "name");
  sensor.camera = CameraFromJson(Require(j, "", "camera"), "camera");
  sensor.depth_scale = PositiveNumber(Require(j, "", "depth_scale"), "depth_scale");
  if (j.contains("intensity_scale"))
    sensor.intensity_scale = PositiveNumber(j["intensity_scale"], "intensity_scale");
  if (j.contains("invalid_raw_values")) {
    const Json& list = j["invalid_raw_values"];
    if (!list.is_array()) Fail("invalid_raw_values", "expected an array of integers 0..65535");
    sensor.invalid_raw_values.clear();
    for (size_t i = 0; i < list.size(); ++i)
      sensor.invalid_raw_values.push_back(static_cast<uint16_t>(
          AsInt(list[i], "invalid_raw_values[" + std::to_string(i) + "]", 0, 65535)));
  }
  if (j.contains("noise")) sensor.noise = NoiseFromJson(j["noise"], "noise");
  if (const std::string problem = ValidateSensor(sensor); !problem.empty()) Fail("", problem);
  return sensor;
}

Json SensorToJson(const SensorDescription& sensor) {
  return Json{{"version", kFormatVersion},
              {"name", sensor.name},
              {"camera", CameraToJson(sensor.camera)},
              {"depth_scale", sensor.depth_scale},
              {"intensity_scale", sensor.intensity_scale},
              {"invalid_raw_values", sensor.invalid_raw_values},
              {"noise", NoiseToJson(sensor.noise)}};
}

Json ParseText(std::string_view text) {
  try {
    return Json::parse(text.begin(), text.end());
  } catch (const Json::parse_error& e) {
    // e.what() carries nlohmann's "[json.exception.parse_error.101] " prefix; keep the rest.
    std::string what = e.what();
    const size_t cut = what.find("] ");
    throw FormatError{"invalid JSON: " + (cut == std::string::npos ? what : what.substr(cut + 2))};
  }
}

// Runs `parse` and turns FormatError (ours) and json exceptions (type surprises) into a message.
template <typename Result, typename Parse>
Result Guarded(Parse parse) {
  Result result;
  try {
    parse(result);
  } catch (const FormatError& e) {
    result = Result{};
    result.error = e.message;
  } catch (const nlohmann::json::exception& e) {
    result = Result{};
    result.error = e.what();
  }
  return result;
}

bool ReadWholeFile(const std::string& path, std::string* text) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream buffer;
  buffer << in.rdbuf();
  *text = buffer.str();
  return !in.bad();
}

std::string WriteWholeFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return path + ": cannot open for writing";
  out << text;
  out.close();
  if (!out) return path + ": write failed";
  return {};
}

}  // namespace

bool SensorDescription::IsInvalidRaw(uint16_t raw) const {
  return std::find(invalid_raw_values.begin(), invalid_raw_values.end(), raw) !=
         invalid_raw_values.end();
}

std::string ValidateSensor(const SensorDescription& sensor) {
  const core::CameraModel& c = sensor.camera;
  if (c.width < 1 || c.width > kMaxImageSide || c.height < 1 || c.height > kMaxImageSide)
    return "camera size must be 1.." + std::to_string(kMaxImageSide) + " pixels per side";
  if (!(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.fx) || !std::isfinite(c.fy))
    return "camera focal lengths must be positive";
  if (!std::isfinite(c.cx) || !std::isfinite(c.cy)) return "camera principal point must be finite";
  if (std::string problem = core::CameraProblem(c); !problem.empty()) return problem;
  if (!(sensor.depth_scale > 0) || !std::isfinite(sensor.depth_scale))
    return "depth_scale must be positive";
  if (!(sensor.intensity_scale > 0) || !std::isfinite(sensor.intensity_scale))
    return "intensity_scale must be positive";
  if (std::string problem = sensor.noise.Validate(); !problem.empty()) return "noise: " + problem;
  return {};
}

SensorLoadResult LoadSensorJson(std::string_view json_text) {
  return Guarded<SensorLoadResult>(
      [&](SensorLoadResult& r) { r.sensor = SensorFromJson(ParseText(json_text)); });
}

std::string SaveSensorJson(const SensorDescription& sensor) {
  return SensorToJson(sensor).dump(2) + "\n";
}

SensorLoadResult LoadSensorFile(const std::string& path) {
  std::string text;
  if (!ReadWholeFile(path, &text)) return {{}, path + ": cannot open for reading"};
  SensorLoadResult result = LoadSensorJson(text);
  if (!result.ok()) result.error = path + ": " + result.error;
  return result;
}

std::string SaveSensorFile(const std::string& path, const SensorDescription& sensor) {
  if (std::string problem = ValidateSensor(sensor); !problem.empty()) return path + ": " + problem;
  return WriteWholeFile(path, SaveSensorJson(sensor));
}

NoiseModelLoadResult LoadNoiseModelJson(std::string_view json_text) {
  return Guarded<NoiseModelLoadResult>(
      [&](NoiseModelLoadResult& r) { r.noise = NoiseFromJson(ParseText(json_text), ""); });
}

std::string SaveNoiseModelJson(const core::NoiseModel& noise) {
  return NoiseToJson(noise).dump(2) + "\n";
}

NoiseModelLoadResult LoadNoiseModelFile(const std::string& path) {
  std::string text;
  if (!ReadWholeFile(path, &text)) return {{}, path + ": cannot open for reading"};
  NoiseModelLoadResult result = LoadNoiseModelJson(text);
  if (!result.ok()) result.error = path + ": " + result.error;
  return result;
}

std::string SaveNoiseModelFile(const std::string& path, const core::NoiseModel& noise) {
  if (std::string problem = noise.Validate(); !problem.empty()) return path + ": " + problem;
  return WriteWholeFile(path, SaveNoiseModelJson(noise));
}

std::optional<SensorDescription> SensorPreset(std::string_view name) {
  SensorDescription sensor;
  sensor.camera = core::TumKinectCamera();
  sensor.noise = core::KinectDepthNoise();
  sensor.intensity_scale = 1;
  if (name == "tum") {
    // TUM RGB-D benchmark's default depth intrinsics; depth PNGs store 5000 per metre.
    sensor.name = "tum";
    sensor.depth_scale = 5000;
    sensor.invalid_raw_values = {0};
    return sensor;
  }
  if (name == "7scenes") {
    // Microsoft 7-Scenes: millimetres, and 65535 also marks missing depth.
    sensor.name = "7scenes";
    sensor.camera.fx = sensor.camera.fy = 585.0;
    sensor.camera.cx = 320.0;
    sensor.camera.cy = 240.0;
    sensor.depth_scale = 1000;
    sensor.invalid_raw_values = {0, 65535};
    return sensor;
  }
  return std::nullopt;
}

std::vector<std::string> SensorPresetNames() { return {"tum", "7scenes"}; }

}  // namespace sightline::io
