#pragma once
// `--source usb[:VID:PID]`: frames from a DP200 on USB. The protocol (dp200_protocol.hpp), the
// frame assembler and a UsbTransport (libusb, or the in-memory fake in tests) put together as a
// FrameSource: range in metres (NaN invalid), intensity, t_capture_ns from the device clock,
// and the sensor description built from what the device reports (size, field of view, serial).
// A live source: Next() blocks until a frame comes; across an unplug it waits, and when the
// transport has reopened the device it configures it again and streams on.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>

#include "robot_agent/frame_source.hpp"
#include "robot_agent/usb/dp200_protocol.hpp"
#include "robot_agent/usb/frame_assembler.hpp"
#include "robot_agent/usb/usb_transport.hpp"

namespace sightline::agent::usb {

struct Dp200SourceConfig {
  std::string spec = "usb";
  Dp200Settings settings;         // sent after every (re)open, then read back and checked
  StreamConfig stream;            // bulk IN pool
  AssemblerConfig assembler;      // oversize limit
  int control_timeout_ms = 1000;  // every control transfer
  int max_frames = 0;             // > 0: the source ends after this many; < 0: it has ended
  size_t queue_frames = 8;        // assembled frames waiting for Next(); beyond, the oldest go
  double native_rate_hz = 30;     // what --help and the status line say (not measured)
};

struct Dp200SourceStats {
  AssemblerStats assembler;      // frames, damage and counter jumps
  uint64_t queue_dropped = 0;    // assembled but dropped because Next() fell behind
  uint64_t size_mismatches = 0;  // a frame whose size is not the device's
  uint64_t disconnects = 0;      // device-left events seen
  uint64_t restarts = 0;         // streaming restarted after a reconnect
};

class Dp200Source : public FrameSource {
 public:
  struct OpenResult {
    std::unique_ptr<Dp200Source> source;
    std::string error;
    bool ok() const { return error.empty(); }
  };
  // Opens the transport, reads the device's description, sends the settings and starts
  // streaming. The error names the failing step and the USB error.
  static OpenResult Open(std::unique_ptr<UsbTransport> transport, Dp200SourceConfig config);
  ~Dp200Source() override;

  const io::SensorDescription& Sensor() const override { return sensor_; }
  int FrameCount() const override { return std::max(config_.max_frames, 0); }  // 0: unbounded
  int NextIndex() const override { return next_; }
  SourceFrame Next() override;
  double NativeRateHz() const override { return config_.native_rate_hz; }
  const std::string& Spec() const override { return config_.spec; }

  // Makes a blocked Next() return the end within ~100 ms (the agent is stopping).
  void Cancel() override;
  const Dp200DeviceInfo& Info() const { return info_; }
  // The device's frame counter of the frame Next() returned last.
  uint32_t LastCounter() const { return last_counter_; }
  Dp200SourceStats Stats() const;

  // The device's frame as a RangeImage: raw range / 65536 * c / (2 f) metres, kRawRangeInvalid
  // as NaN, intensity as is. Precondition: payload size = width * height * 4.
  static core::RangeImage Convert(const AssembledFrame& frame);

 private:
  Dp200Source(std::unique_ptr<UsbTransport> transport, Dp200SourceConfig config);
  std::string StartDevice(bool first);  // empty on success
  void OnBuffer(const TransferBuffer& buffer);
  void OnDevice(DeviceEvent event);

  std::unique_ptr<UsbTransport> transport_;
  Dp200SourceConfig config_;
  io::SensorDescription sensor_;
  Dp200DeviceInfo info_;
  int next_ = 0;
  std::atomic<bool> cancelled_{false};
  bool streaming_ = false;  // capture thread only
  // Capture times (capture thread only): the device's clock, re-anchored after every restart so
  // that time keeps running forward across a replug (a replugged device's clock starts over).
  bool reanchor_ = true;
  int64_t anchor_device_us_ = 0;
  int64_t anchor_ns_ = 0;
  int64_t last_t_ns_ = 0;
  std::chrono::steady_clock::time_point last_frame_at_;
  uint32_t last_counter_ = 0;

  mutable std::mutex mutex_;  // guards everything below
  std::condition_variable changed_;
  FrameAssembler assembler_;  // fed by the transport's thread
  std::deque<AssembledFrame> queue_;
  bool device_left_ = false;
  bool device_arrived_ = false;
  Dp200SourceStats stats_;
};

// The sensor description of a device: a pinhole camera with its field of view centred, radial
// ranges, and the DP200 noise model of the simulator until the unit is calibrated.
io::SensorDescription SensorFromDeviceInfo(const Dp200DeviceInfo& info);

}  // namespace sightline::agent::usb
