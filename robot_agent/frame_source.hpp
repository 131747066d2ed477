#pragma once
// Where the agent's frames come from, behind one interface:
//   sim          the core simulator's robot run (core/sim), 64x64 DP200 with intensity
//   replay:DIR   a TUM-layout dataset folder (io/dataset.hpp)
//   usb[:...]    a DP200 on USB, live (robot_agent/usb/, docs/dp200-usb.md)
// Each source describes its sensor (camera + noise model) and yields frames in order: range in
// metres (NaN invalid), intensity when the sensor has it, t_capture_ns set.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/range_image.hpp"
#include "io/sensor_file.hpp"
#include "robot_agent/usb/dp200_protocol.hpp"

namespace sightline::agent {

// One step of a source: a frame, the end (no frame, no error), or an error.
struct SourceFrame {
  std::optional<core::RangeImage> image;
  std::string error;  // names the file or the cause
  // Frames passed over before this one because they could not be read (a damaged file of a
  // replay), one line each naming it: logged, not fatal.
  std::vector<std::string> skipped;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The sensor the frames are measured with (sent with Sessions.Create).
  virtual const io::SensorDescription& Sensor() const = 0;
  // Frames this source gives in all, counting from its first (not from the start index).
  virtual int FrameCount() const = 0;
  // Index of the frame Next() returns next (0-based).
  virtual int NextIndex() const = 0;
  virtual SourceFrame Next() = 0;
  // The capture rate the data was recorded at, Hz (for --help and the status line).
  virtual double NativeRateHz() const = 0;
  // The spec it was made from, e.g. "sim" or "replay:/data/run1".
  virtual const std::string& Spec() const = 0;
  // Makes a Next() that waits for a live sensor return the end soon (the agent is stopping).
  // Finite sources never wait, so for them it does nothing.
  virtual void Cancel() {}
};

struct SourceOptions {
  std::string spec;                   // "sim" | "replay:DIR" | "usb[:VID:PID]"
  std::optional<std::string> sensor;  // --sensor FILE|PRESET (replay only)
  int max_frames = 0;                 // > 0: at most this many frames in all
  int start_index = 0;                // resume: frames before it were delivered already
  usb::Dp200Settings dp200;           // usb: the device settings sent after every (re)open
  std::function<void(const std::string&)> log;  // usb: connection events, one line each
};

struct SourceOpenResult {
  std::unique_ptr<FrameSource> source;
  std::string error;
  bool usage_error = false;  // the spec or flags are wrong (exit 2), not the data (exit 1)
  bool ok() const { return error.empty(); }
};

SourceOpenResult OpenFrameSource(const SourceOptions& options);

}  // namespace sightline::agent
