#include "io/dataset.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <system_error>

#include "core/tum_format.hpp"
#include "io/camera_intrinsics_file.hpp"
#include "io/png16.hpp"
#include "io/seven_scenes_folder.hpp"

namespace sightline::io {
namespace {

namespace fs = std::filesystem;

struct IndexEntry {
  double t_s = 0;
  std::string path;  // as written, relative to the folder
};

// Parses "timestamp path" lines. Returns an empty string on success.
std::string ReadIndex(const std::string& file, std::vector<IndexEntry>* entries) {
  std::ifstream in(file);
  if (!in) return file + ": cannot open for reading";
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::string where = file + ": line " + std::to_string(line_number) + ": ";
    const size_t stamp_end = line.find_first_of(" \t,", first);
    if (stamp_end == std::string::npos) return where + "expected \"timestamp path\"";
    IndexEntry entry;
    const auto [end, ec] = std::from_chars(line.data() + first, line.data() + stamp_end, entry.t_s);
    if (ec != std::errc() || end != line.data() + stamp_end || !std::isfinite(entry.t_s))
      return where + "bad timestamp '" + line.substr(first, stamp_end - first) + "'";
    const size_t path_begin = line.find_first_not_of(" \t,", stamp_end);
    if (path_begin == std::string::npos) return where + "missing path after the timestamp";
    const size_t path_end = line.find_last_not_of(" \t");
    entry.path = line.substr(path_begin, path_end + 1 - path_begin);  // paths may hold spaces
    entries->push_back(std::move(entry));
  }
  if (in.bad()) return file + ": read error";
  return {};
}

std::string Resolve(const std::string& folder, const std::string& path) {
  const fs::path p(path);
  return p.is_absolute() ? path : (fs::path(folder) / p).string();
}

// Raw 16-bit value of a range; 0 (invalid) when it cannot be represented.
uint16_t RangeToRaw(float range_m, double depth_scale) {
  if (!std::isfinite(range_m)) return 0;
  const double raw = std::round(static_cast<double>(range_m) * depth_scale);
  return (raw >= 1 && raw <= 65535) ? static_cast<uint16_t>(raw) : 0;
}

uint16_t IntensityToRaw(float intensity, double intensity_scale) {
  if (!std::isfinite(intensity)) return 0;
  const double raw = std::round(static_cast<double>(intensity) * intensity_scale);
  return static_cast<uint16_t>(std::clamp(raw, 0.0, 65535.0));
}

// depth.txt's frames: their stamps and folder-joined paths, each checked to exist.
std::string ReadDepthIndex(const std::string& folder, const std::string& depth_index,
                           std::vector<double>* stamps, std::vector<std::string>* paths) {
  std::vector<IndexEntry> depth;
  if (std::string e = ReadIndex(depth_index, &depth); !e.empty()) return e;
  if (depth.empty()) return depth_index + ": no frames";
  std::error_code ec;
  for (const IndexEntry& entry : depth) {
    stamps->push_back(entry.t_s);
    paths->push_back(Resolve(folder, entry.path));
    if (!fs::is_regular_file(paths->back(), ec))
      return depth_index + ": frame at t=" + std::to_string(entry.t_s) + ": " + paths->back() +
             " does not exist";
  }
  return {};
}

std::string Decimal(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", value);
  return text;
}

std::string CameraText(const core::CameraModel& c) {
  return std::to_string(c.width) + "x" + std::to_string(c.height) + ", fx " + Decimal(c.fx) +
         ", fy " + Decimal(c.fy) + ", cx " + Decimal(c.cx) + ", cy " + Decimal(c.cy);
}

// The camera a preset `sensor` takes from `folder`'s camera-intrinsics.txt and its first
// readable frame of `frames` (a damaged one is skipped when tracking). Returns an error, or empty
// with a note saying what was used.
std::string ApplyFolderIntrinsics(const std::string& folder, const std::vector<std::string>& frames,
                                  SensorDescription* sensor, std::vector<std::string>* notes) {
  const std::string file = (fs::path(folder) / kCameraIntrinsicsFileName).string();
  std::error_code ec;
  if (!fs::exists(file, ec)) return {};
  const CameraIntrinsicsLoadResult loaded = LoadCameraIntrinsicsFile(file);
  if (!loaded.ok())
    return loaded.error + " (correct it, remove it, or describe the camera in a sensor.json)";
  Png16ReadResult frame;
  for (const std::string& path : frames)
    if ((frame = ReadPng16(path)).ok()) break;
  if (!frame.ok()) return file + ": no frame readable to take the image size from: " + frame.error;
  const core::CameraModel preset = sensor->camera;
  core::CameraModel& camera = sensor->camera;
  camera.width = frame.image.width;
  camera.height = frame.image.height;
  camera.fx = loaded.intrinsics.fx;
  camera.fy = loaded.intrinsics.fy;
  camera.cx = loaded.intrinsics.cx;
  camera.cy = loaded.intrinsics.cy;
  // A principal point off the image is a matrix for another resolution (or no matrix at all):
  // said first, since the field of view is then wrong too.
  if (!(camera.cx >= 0 && camera.cx <= camera.width && camera.cy >= 0 &&
        camera.cy <= camera.height))
    return file + ": principal point (" + Decimal(camera.cx) + ", " + Decimal(camera.cy) +
           ") lies outside the " + std::to_string(camera.width) + "x" +
           std::to_string(camera.height) + " frames";
  if (std::string problem = ValidateSensor(*sensor); !problem.empty()) return file + ": " + problem;
  const bool same = camera.width == preset.width && camera.height == preset.height &&
                    camera.fx == preset.fx && camera.fy == preset.fy && camera.cx == preset.cx &&
                    camera.cy == preset.cy;
  notes->push_back(
      "camera from " + file + ": " + CameraText(camera) +
      (same ? " (the same as the " + sensor->name + " preset's)"
            : " (instead of the " + sensor->name + " preset's " + CameraText(preset) + ")"));
  return {};
}

}  // namespace

namespace {

// A note when `folder`'s own sensor.json describes another camera than the one `opened` uses: a
// preset's intrinsics are a model's defaults, and a camera calibrated for the folder differs
// (TUM fr1/desk: cy 255.3 against the tum preset's 239.5 tracked at 22.8 cm ATE instead of 3.9).
void NoteAnOverriddenSensorFile(const std::string& folder, const std::string& sensor_argument,
                                DatasetOpenResult* opened) {
  if (!opened->ok()) return;
  const std::string own = (fs::path(folder) / "sensor.json").string();
  std::error_code ec;
  if (!fs::exists(own, ec)) return;
  const SensorLoadResult loaded = LoadSensorFile(own);
  if (!loaded.ok()) return;
  const core::CameraModel& used = opened->reader->Sensor().camera;
  const core::CameraModel& c = loaded.sensor.camera;
  if (c.width == used.width && c.height == used.height && c.fx == used.fx && c.fy == used.fy &&
      c.cx == used.cx && c.cy == used.cy)
    return;
  opened->notes.push_back(own + " describes this folder's camera as " + CameraText(c) +
                          "; --sensor " + sensor_argument + " overrides it with " +
                          CameraText(used) + " (leave --sensor out to use it)");
}

}  // namespace

DatasetOpenResult OpenDataset(const std::string& folder, const std::string& sensor_argument) {
  if (sensor_argument.empty()) return DatasetReader::Open(folder);
  DatasetOpenResult opened;
  if (std::optional<SensorDescription> preset = SensorPreset(sensor_argument)) {
    opened = DatasetReader::Open(folder, preset, SensorSource::kPreset);
  } else {
    SensorLoadResult loaded = LoadSensorFile(sensor_argument);
    if (!loaded.ok()) {
      opened.error = "--sensor: " + loaded.error;
      return opened;
    }
    opened = DatasetReader::Open(folder, loaded.sensor);
  }
  NoteAnOverriddenSensorFile(folder, sensor_argument, &opened);
  return opened;
}

DatasetOpenResult DatasetReader::Open(const std::string& folder,
                                      const std::optional<SensorDescription>& sensor,
                                      SensorSource source) {
  DatasetOpenResult result;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    result.error = folder + ": no such dataset folder";
    return result;
  }
  DatasetReader reader;
  reader.folder_ = folder;

  if (sensor) {
    if (std::string problem = ValidateSensor(*sensor); !problem.empty()) {
      result.error = "supplied sensor: " + problem;
      return result;
    }
    reader.sensor_ = *sensor;
  } else {
    const std::string sensor_file = (fs::path(folder) / "sensor.json").string();
    if (!fs::exists(sensor_file, ec)) {
      result.error = sensor_file +
                     ": missing (write one, see docs/sensor-format.md, or name a "
                     "preset such as 7scenes or tum)";
      return result;
    }
    SensorLoadResult loaded = LoadSensorFile(sensor_file);
    if (!loaded.ok()) {
      result.error = loaded.error;
      return result;
    }
    reader.sensor_ = std::move(loaded.sensor);
  }
  // A bit per raw value: a search of the invalid values per pixel took 6 % of a 7-Scenes run
  // (perf). Not a table of all 65536 ranges: building that per Open cost the dataset fuzzer
  // 60 % of its inputs per second.
  for (const uint16_t raw : reader.sensor_.invalid_raw_values) reader.invalid_raw_.set(raw);

  const std::string depth_index = (fs::path(folder) / "depth.txt").string();
  std::optional<core::Trajectory> frame_poses;  // the 7-Scenes layout's pose.txt files
  if (fs::exists(depth_index, ec)) {
    if (std::string e =
            ReadDepthIndex(folder, depth_index, &reader.timestamps_s_, &reader.depth_paths_);
        !e.empty()) {
      result.error = e;
      return result;
    }
  } else {
    SevenScenesIndex frames = IndexSevenScenesFolder(folder);
    if (!frames.ok()) {
      result.error = frames.error;
      return result;
    }
    if (frames.depth_paths.empty()) {
      result.error = depth_index +
                     ": missing (a dataset folder needs a depth.txt, or frame-NNNNNN.depth.png "
                     "files as 7-Scenes' sequence folders have)";
      return result;
    }
    result.notes.push_back(folder + ": " + std::to_string(frames.depth_paths.size()) +
                           " frames in the 7-Scenes layout (frame-NNNNNN.depth.png, stamped at "
                           "30 Hz), " +
                           std::to_string(frames.ground_truth.size()) +
                           " poses from their pose.txt");
    reader.timestamps_s_ = std::move(frames.t_s);
    reader.depth_paths_ = std::move(frames.depth_paths);
    if (!frames.ground_truth.empty()) frame_poses = std::move(frames.ground_truth);
  }

  if (sensor && source == SensorSource::kPreset) {
    if (std::string e =
            ApplyFolderIntrinsics(folder, reader.depth_paths_, &reader.sensor_, &result.notes);
        !e.empty()) {
      result.error = e;
      return result;
    }
  }

  reader.intensity_paths_.assign(reader.depth_paths_.size(), std::string());
  const std::string intensity_index = (fs::path(folder) / "intensity.txt").string();
  if (fs::exists(intensity_index, ec)) {
    std::vector<IndexEntry> intensity;
    if (std::string e = ReadIndex(intensity_index, &intensity); !e.empty()) {
      result.error = e;
      return result;
    }
    std::stable_sort(intensity.begin(), intensity.end(),
                     [](const IndexEntry& a, const IndexEntry& b) { return a.t_s < b.t_s; });
    for (size_t i = 0; i < reader.depth_paths_.size(); ++i) {
      // Nearest intensity stamp (either neighbour of lower_bound), if within the window.
      const double t = reader.timestamps_s_[i];
      const auto it = std::lower_bound(intensity.begin(), intensity.end(), t,
                                       [](const IndexEntry& e, double s) { return e.t_s < s; });
      const IndexEntry* best = nullptr;
      double best_diff = std::numeric_limits<double>::infinity();
      for (auto c : {it, it == intensity.begin() ? intensity.end() : std::prev(it)}) {
        if (c == intensity.end()) continue;
        const double d = std::abs(c->t_s - t);
        if (d <= kIntensityMatchMaxDiffS && d < best_diff) {
          best = &*c;
          best_diff = d;
        }
      }
      if (!best) continue;
      reader.intensity_paths_[i] = Resolve(folder, best->path);
      reader.has_intensity_ = true;
      if (!fs::is_regular_file(reader.intensity_paths_[i], ec)) {
        result.error = intensity_index + ": frame at t=" + std::to_string(best->t_s) + ": " +
                       reader.intensity_paths_[i] + " does not exist";
        return result;
      }
    }
  }

  const std::string gt_file = (fs::path(folder) / "groundtruth.txt").string();
  if (fs::exists(gt_file, ec)) {
    std::ifstream in(gt_file);
    if (!in) {
      result.error = gt_file + ": cannot open for reading";
      return result;
    }
    core::TumReadResult gt = core::ReadTum(in);
    if (!gt.ok()) {
      result.error = gt_file + ": " + gt.error;
      return result;
    }
    reader.ground_truth_ = std::move(gt.trajectory);
  } else {
    reader.ground_truth_ = std::move(frame_poses);
  }
  result.reader = std::move(reader);
  return result;
}

FrameLoadResult DatasetReader::LoadFrame(int i) const {
  FrameLoadResult result;
  if (i < 0 || i >= FrameCount()) {
    result.error = folder_ + ": frame " + std::to_string(i) + " out of range 0.." +
                   std::to_string(FrameCount() - 1);
    return result;
  }
  const core::CameraModel& camera = sensor_.camera;
  Png16ReadResult depth = ReadPng16(depth_paths_[i]);
  if (!depth.ok()) {
    result.error = depth.error;
    return result;
  }
  if (depth.image.width != camera.width || depth.image.height != camera.height) {
    result.error = depth_paths_[i] + ": " + std::to_string(depth.image.width) + "x" +
                   std::to_string(depth.image.height) + " but the sensor is " +
                   std::to_string(camera.width) + "x" + std::to_string(camera.height);
    return result;
  }
  const bool with_intensity = !intensity_paths_[i].empty();
  core::RangeImage image(camera.width, camera.height, with_intensity);
  image.t_capture_ns = std::llround(timestamps_s_[i] * 1e9);
  const double m_per_raw = 1.0 / sensor_.depth_scale;
  for (size_t k = 0; k < depth.image.pixels.size(); ++k) {
    const uint16_t raw = depth.image.pixels[k];
    image.range_m[k] =
        invalid_raw_[raw] ? core::kInvalidRange : static_cast<float>(raw * m_per_raw);
  }
  if (with_intensity) {
    Png16ReadResult intensity = ReadPng16(intensity_paths_[i]);
    if (!intensity.ok()) {
      result.error = intensity.error;
      return result;
    }
    if (intensity.image.width != camera.width || intensity.image.height != camera.height) {
      result.error = intensity_paths_[i] + ": size differs from the depth frame";
      return result;
    }
    const double units_per_raw = 1.0 / sensor_.intensity_scale;
    for (size_t k = 0; k < intensity.image.pixels.size(); ++k)
      image.intensity[k] = static_cast<float>(intensity.image.pixels[k] * units_per_raw);
  }
  result.image = std::move(image);
  return result;
}

DatasetCreateResult DatasetWriter::Create(const std::string& folder,
                                          const SensorDescription& sensor) {
  DatasetCreateResult result;
  if (!sensor.IsInvalidRaw(0)) {
    result.error = folder + ": the sensor must list raw 0 as invalid (NaN ranges are stored as 0)";
    return result;
  }
  std::error_code ec;
  fs::create_directories(fs::path(folder) / "depth", ec);
  if (ec) {
    result.error = folder + ": cannot create: " + ec.message();
    return result;
  }
  if (std::string e = SaveSensorFile((fs::path(folder) / "sensor.json").string(), sensor);
      !e.empty()) {
    result.error = e;
    return result;
  }
  DatasetWriter writer;
  writer.folder_ = folder;
  writer.sensor_ = sensor;
  const std::string depth_index = (fs::path(folder) / "depth.txt").string();
  writer.depth_index_.open(depth_index, std::ios::trunc);
  if (!writer.depth_index_) {
    result.error = depth_index + ": cannot open for writing";
    return result;
  }
  writer.depth_index_ << "# depth frames: raw / " << sensor.depth_scale << " = metres\n"
                      << "# timestamp filename\n";
  // A stale intensity.txt from an earlier run would be matched against the new frames.
  fs::remove(fs::path(folder) / "intensity.txt", ec);
  result.writer = std::move(writer);
  return result;
}

std::string DatasetWriter::WriteFrame(const core::RangeImage& image) {
  const core::CameraModel& camera = sensor_.camera;
  if (image.width != camera.width || image.height != camera.height ||
      image.range_m.size() != static_cast<size_t>(image.width) * image.height ||
      (image.HasIntensity() && image.intensity.size() != image.range_m.size()))
    return folder_ + ": frame is " + std::to_string(image.width) + "x" +
           std::to_string(image.height) + " but the sensor is " + std::to_string(camera.width) +
           "x" + std::to_string(camera.height);
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", frames_written_);
  // Seconds with 9 decimals, formatted from the integer so the text is exact at any epoch.
  char stamp[64];
  const int64_t ns = image.t_capture_ns;
  if (ns >= 0) {
    std::snprintf(stamp, sizeof(stamp), "%lld.%09lld", static_cast<long long>(ns / 1000000000),
                  static_cast<long long>(ns % 1000000000));
  } else {
    std::snprintf(stamp, sizeof(stamp), "%.9f", static_cast<double>(ns) * 1e-9);
  }

  Image16 raw{image.width, image.height, std::vector<uint16_t>(image.range_m.size())};
  for (size_t k = 0; k < image.range_m.size(); ++k)
    raw.pixels[k] = RangeToRaw(image.range_m[k], sensor_.depth_scale);
  const std::string depth_rel = std::string("depth/") + name;
  if (std::string e = WritePng16((fs::path(folder_) / depth_rel).string(), raw); !e.empty())
    return e;

  if (image.HasIntensity()) {
    if (!intensity_index_.is_open()) {
      std::error_code ec;
      fs::create_directories(fs::path(folder_) / "intensity", ec);
      const std::string index = (fs::path(folder_) / "intensity.txt").string();
      intensity_index_.open(index, std::ios::trunc);
      if (ec || !intensity_index_) return index + ": cannot open for writing";
      intensity_index_ << "# intensity frames: raw / " << sensor_.intensity_scale
                       << " = sensor units\n# timestamp filename\n";
    }
    for (size_t k = 0; k < image.intensity.size(); ++k)
      raw.pixels[k] = IntensityToRaw(image.intensity[k], sensor_.intensity_scale);
    const std::string intensity_rel = std::string("intensity/") + name;
    if (std::string e = WritePng16((fs::path(folder_) / intensity_rel).string(), raw); !e.empty())
      return e;
    intensity_index_ << stamp << ' ' << intensity_rel << '\n' << std::flush;
    if (!intensity_index_) return folder_ + "/intensity.txt: write failed";
  }
  // The depth line goes last: a frame is listed only once all its files exist.
  depth_index_ << stamp << ' ' << depth_rel << '\n' << std::flush;
  if (!depth_index_) return folder_ + "/depth.txt: write failed";
  ++frames_written_;
  return {};
}

std::string DatasetWriter::WriteGroundTruth(const core::Trajectory& T_world_sensor_over_time) {
  const std::string file = (fs::path(folder_) / "groundtruth.txt").string();
  std::ofstream out(file, std::ios::trunc);
  if (!out) return file + ": cannot open for writing";
  core::WriteTum(out, T_world_sensor_over_time);
  out.close();
  if (!out) return file + ": write failed";
  return {};
}

}  // namespace sightline::io
