#pragma once
// Dataset folders in the TUM RGB-D layout:
//   depth.txt        "timestamp path" lines ('#' comments), paths relative to the folder,
//                    naming 16-bit PNG range frames
//   intensity.txt    optional, same form; matched to depth frames by nearest stamp (<= 0.02 s)
//   groundtruth.txt  optional TUM trajectory (T_world_sensor)
//   sensor.json      the SensorDescription (docs/sensor-format.md), unless the caller supplies one
//   camera-intrinsics.txt  optional 3x3 camera matrix (io/camera_intrinsics_file.hpp), read when
//                    the caller supplies a preset sensor (see SensorSource)
// or, without a depth.txt, 7-Scenes' own sequence layout (io/seven_scenes_folder.hpp:
// frame-NNNNNN.depth.png at 30 Hz, the ground truth from frame-NNNNNN.pose.txt).
#include <bitset>
#include <cstdint>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "core/range_image.hpp"
#include "core/trajectory.hpp"
#include "io/sensor_file.hpp"

namespace sightline::io {

inline constexpr double kIntensityMatchMaxDiffS = 0.02;

struct FrameLoadResult {
  core::RangeImage image;
  std::string error;  // names the file
  bool ok() const { return error.empty(); }
};

inline constexpr char kCameraIntrinsicsFileName[] = "camera-intrinsics.txt";

struct DatasetOpenResult;

// Where a supplied sensor comes from. A sensor.json describes one camera exactly; a preset
// (SensorPreset) only a kind of camera, e.g. a Kinect at its typical intrinsics: for a preset the
// folder's camera-intrinsics.txt, when there is one, gives the focal lengths and principal point,
// and the first depth frame the image size.
enum class SensorSource { kDescription, kPreset };

class DatasetReader {
 public:
  // Opens `folder`: parses the index files, checks that every named PNG exists, and loads
  // sensor.json unless `sensor` is given (which then wins over any sensor.json). Errors name the
  // file and, for index files, the line.
  static DatasetOpenResult Open(const std::string& folder,
                                const std::optional<SensorDescription>& sensor = std::nullopt,
                                SensorSource source = SensorSource::kDescription);

  int FrameCount() const { return static_cast<int>(timestamps_s_.size()); }
  const std::vector<double>& TimestampsS() const { return timestamps_s_; }  // depth stamps, s
  const SensorDescription& Sensor() const { return sensor_; }
  const std::optional<core::Trajectory>& GroundTruth() const { return ground_truth_; }
  bool HasIntensity() const { return has_intensity_; }
  const std::string& Folder() const { return folder_; }

  // Frame i (0 <= i < FrameCount()) in the camera's range kind: range = raw / depth_scale (m),
  // raw values listed as invalid -> NaN; intensity = raw / intensity_scale when this frame has a
  // matched intensity frame (else empty); t_capture_ns from the depth stamp.
  FrameLoadResult LoadFrame(int i) const;

 private:
  std::string folder_;
  SensorDescription sensor_;
  std::bitset<65536> invalid_raw_;  // sensor_.invalid_raw_values, one bit per raw depth value
  std::vector<double> timestamps_s_;
  std::vector<std::string> depth_paths_;      // absolute or folder-joined
  std::vector<std::string> intensity_paths_;  // per depth frame; empty = no match
  bool has_intensity_ = false;
  std::optional<core::Trajectory> ground_truth_;
};

struct DatasetOpenResult {
  std::optional<DatasetReader> reader;
  std::string error;
  // What a user should be told, e.g. the camera camera-intrinsics.txt gave (a line each).
  std::vector<std::string> notes;
  bool ok() const { return error.empty(); }
};

// A folder as the tools' `DIR [--sensor NAME|FILE]` arguments name it: `sensor_argument` a
// preset's name (SensorPresetNames, read as SensorSource::kPreset), a sensor.json path, or empty
// for the folder's own sensor.json. Errors about the argument start with "--sensor: ".
DatasetOpenResult OpenDataset(const std::string& folder, const std::string& sensor_argument);

struct DatasetCreateResult;

// Writes a dataset folder that DatasetReader reads back. Frames go to depth/NNNNNN.png (and
// intensity/NNNNNN.png), index lines are appended and flushed as frames are written.
class DatasetWriter {
 public:
  // Creates `folder` (and parents) and writes sensor.json. The sensor must list raw 0 as
  // invalid, because NaN ranges are stored as 0.
  static DatasetCreateResult Create(const std::string& folder, const SensorDescription& sensor);

  // Appends a frame stamped image.t_capture_ns. Size must match the sensor's camera. Range:
  // raw = round(range_m * depth_scale); NaN, <= 0 or beyond 65535 -> 0. Intensity (when
  // present): raw = round(intensity * intensity_scale) clamped to 0..65535, NaN -> 0.
  // Returns an empty string on success, otherwise a message naming the file.
  std::string WriteFrame(const core::RangeImage& image);
  // Writes groundtruth.txt (TUM), replacing any earlier one.
  std::string WriteGroundTruth(const core::Trajectory& T_world_sensor_over_time);

  int FramesWritten() const { return frames_written_; }

 private:
  std::string folder_;
  SensorDescription sensor_;
  std::ofstream depth_index_;
  std::ofstream intensity_index_;  // opened with the first frame that has intensity
  int frames_written_ = 0;
};

struct DatasetCreateResult {
  std::optional<DatasetWriter> writer;
  std::string error;
  bool ok() const { return error.empty(); }
};

}  // namespace sightline::io
