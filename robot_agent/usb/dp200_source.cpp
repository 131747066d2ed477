#include "robot_agent/usb/dp200_source.hpp"

#include <chrono>
#include <cmath>
#include <thread>
#include <utility>

#include "core/sim/dp200_noise_model.hpp"

namespace sightline::agent::usb {
namespace {

constexpr auto kWaitSlice = std::chrono::milliseconds(100);
constexpr int kRestartRetries = 3;
constexpr auto kRestartRetryDelay = std::chrono::milliseconds(200);

std::string Describe(const char* step, const UsbResult& result) {
  return std::string(step) + " failed (" + UsbStatusName(result.status) + "): " + result.error;
}

}  // namespace

io::SensorDescription SensorFromDeviceInfo(const Dp200DeviceInfo& info) {
  io::SensorDescription sensor;
  sensor.name = "dp200-usb" + (info.serial.empty() ? std::string() : ":" + info.serial);
  core::CameraModel& camera = sensor.camera;
  camera.width = info.width;
  camera.height = info.height;
  const double fov_h_rad = info.fov_h_microrad * 1e-6;
  const double fov_v_rad = info.fov_v_microrad * 1e-6;
  camera.fx = 0.5 * info.width / std::tan(0.5 * fov_h_rad);
  camera.fy = 0.5 * info.height / std::tan(0.5 * fov_v_rad);
  camera.cx = 0.5 * (info.width - 1);
  camera.cy = 0.5 * (info.height - 1);
  camera.range_kind = core::RangeKind::kRadial;  // phase ToF measures along the line of sight
  sensor.noise = core::sim::Dp200NoiseModel();
  return sensor;
}

core::RangeImage Dp200Source::Convert(const AssembledFrame& frame) {
  const FrameHeader& h = frame.header;
  core::RangeImage image(h.width, h.height, /*with_intensity=*/true);
  const double metres_per_raw = UnambiguousRangeM(h.modulation_frequency_hz) / 65536.0;
  const uint8_t* p = frame.payload.data();
  const size_t pixels = static_cast<size_t>(h.width) * h.height;
  for (size_t i = 0; i < pixels; ++i, p += kBytesPerPixel) {
    const uint16_t raw_range = static_cast<uint16_t>(p[0] | (p[1] << 8));
    const uint16_t raw_intensity = static_cast<uint16_t>(p[2] | (p[3] << 8));
    image.range_m[i] = raw_range == kRawRangeInvalid
                           ? core::kInvalidRange
                           : static_cast<float>(raw_range * metres_per_raw);
    image.intensity[i] = raw_intensity;
  }
  return image;
}

Dp200Source::Dp200Source(std::unique_ptr<UsbTransport> transport, Dp200SourceConfig config)
    : transport_(std::move(transport)), config_(std::move(config)), assembler_(config_.assembler) {}

Dp200Source::~Dp200Source() {
  if (streaming_) transport_->ControlOut(EncodeStopStreaming(), config_.control_timeout_ms);
  transport_->StopStreaming();
  transport_->Close();
}

Dp200Source::OpenResult Dp200Source::Open(std::unique_ptr<UsbTransport> transport,
                                          Dp200SourceConfig config) {
  OpenResult result;
  if (std::string error = ValidateSettings(config.settings); !error.empty()) {
    result.error = "DP200 settings: " + error;
    return result;
  }
  std::unique_ptr<Dp200Source> source(new Dp200Source(std::move(transport), std::move(config)));
  Dp200Source* self = source.get();
  source->transport_->SetDeviceCallback([self](DeviceEvent event) { self->OnDevice(event); });
  if (UsbResult opened = source->transport_->Open(); !opened.ok()) {
    result.error = Describe("opening the DP200", opened);
    return result;
  }
  if (std::string error = source->StartDevice(/*first=*/true); !error.empty()) {
    result.error = error;
    return result;
  }
  result.source = std::move(source);
  return result;
}

std::string Dp200Source::StartDevice(bool first) {
  const int timeout_ms = config_.control_timeout_ms;
  const ControlInResult info_reply = transport_->ControlIn(EncodeGetDeviceInfo(), timeout_ms);
  if (!info_reply.result.ok()) return Describe("reading the device info", info_reply.result);
  const std::optional<Dp200DeviceInfo> info = DecodeDeviceInfo(info_reply.data);
  if (!info)
    return "the device info is malformed (" + std::to_string(info_reply.data.size()) + " bytes)";
  if (info->protocol_version != kDp200ProtocolVersion)
    return "the device speaks protocol " + std::to_string(info->protocol_version) + ", not " +
           std::to_string(kDp200ProtocolVersion);
  if (first) {
    info_ = *info;
    sensor_ = SensorFromDeviceInfo(info_);
  } else if (info->width != info_.width || info->height != info_.height ||
             info->serial != info_.serial) {
    return "a different device came back (serial '" + info->serial + "', " +
           std::to_string(info->width) + "x" + std::to_string(info->height) + ")";
  }
  const Dp200Settings& s = config_.settings;
  for (const ControlRequest& request :
       {EncodeSetModulationFrequency(s.modulation_frequency_hz),
        EncodeSetShutterTime(s.shutter_time_us), EncodeSetCmrCount(s.cmr_count)}) {
    if (UsbResult r = transport_->ControlOut(request, timeout_ms); !r.ok())
      return Describe("configuring the device", r);
  }
  const ControlInResult settings_reply = transport_->ControlIn(EncodeGetSettings(), timeout_ms);
  if (!settings_reply.result.ok())
    return Describe("reading the settings back", settings_reply.result);
  const std::optional<Dp200Settings> applied = DecodeSettings(settings_reply.data);
  if (!applied || applied->modulation_frequency_hz != s.modulation_frequency_hz ||
      applied->shutter_time_us != s.shutter_time_us || applied->cmr_count != s.cmr_count)
    return "the device did not apply the settings";
  {
    std::lock_guard lock(mutex_);
    assembler_.Reset();
  }
  // Transfers first, then the start request, so the first frame finds a buffer.
  if (UsbResult r = transport_->StartStreaming(
          config_.stream, [this](const TransferBuffer& buffer) { OnBuffer(buffer); });
      !r.ok())
    return Describe("starting the bulk stream", r);
  if (UsbResult r = transport_->ControlOut(EncodeStartStreaming(), timeout_ms); !r.ok()) {
    transport_->StopStreaming();
    return Describe("starting the device", r);
  }
  streaming_ = true;
  reanchor_ = true;
  return "";
}

void Dp200Source::OnBuffer(const TransferBuffer& buffer) {
  std::lock_guard lock(mutex_);
  std::optional<AssembledFrame> frame;
  if (buffer.status == UsbStatus::kOk)
    frame = assembler_.Push(buffer.data, buffer.capacity);
  else
    assembler_.PushError();
  if (!frame) return;
  if (frame->header.width != info_.width || frame->header.height != info_.height) {
    ++stats_.size_mismatches;
    return;
  }
  if (queue_.size() >= config_.queue_frames) {
    queue_.pop_front();
    ++stats_.queue_dropped;
  }
  queue_.push_back(std::move(*frame));
  changed_.notify_all();
}

void Dp200Source::OnDevice(DeviceEvent event) {
  std::lock_guard lock(mutex_);
  if (event == DeviceEvent::kLeft) {
    device_left_ = true;
    ++stats_.disconnects;
  } else {
    device_arrived_ = true;
  }
  changed_.notify_all();
}

void Dp200Source::Cancel() {
  cancelled_ = true;
  std::lock_guard lock(mutex_);
  changed_.notify_all();
}

SourceFrame Dp200Source::Next() {
  while (true) {
    if (cancelled_ || (config_.max_frames != 0 && next_ >= config_.max_frames)) return {};
    std::unique_lock lock(mutex_);
    changed_.wait_for(lock, kWaitSlice, [&] {
      return cancelled_ || !queue_.empty() || device_left_ || device_arrived_;
    });
    if (!queue_.empty()) {
      AssembledFrame frame = std::move(queue_.front());
      queue_.pop_front();
      lock.unlock();
      SourceFrame out;
      out.image = Convert(frame);
      const auto now = std::chrono::steady_clock::now();
      const int64_t device_us = static_cast<int64_t>(frame.header.timestamp_us);
      if (reanchor_) {
        reanchor_ = false;
        anchor_device_us_ = device_us;
        // The first frame keeps the device's time; after a restart, the host's elapsed time.
        anchor_ns_ = next_ == 0
                         ? device_us * 1000
                         : last_t_ns_ + std::max<int64_t>(
                                            1, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                   now - last_frame_at_)
                                                   .count());
      }
      out.image->t_capture_ns =
          std::max(last_t_ns_ + 1, anchor_ns_ + (device_us - anchor_device_us_) * 1000);
      last_t_ns_ = out.image->t_capture_ns;
      last_frame_at_ = now;
      last_counter_ = frame.header.counter;
      ++next_;
      return out;
    }
    if (device_left_) {
      device_left_ = false;
      lock.unlock();
      // The transfers all came back (or are coming back) with "no device": drain and free them.
      transport_->StopStreaming();
      streaming_ = false;
      continue;
    }
    if (device_arrived_) {
      device_arrived_ = false;
      lock.unlock();
      if (streaming_) transport_->StopStreaming();
      streaming_ = false;
      // A device that has just come back may not answer at once: a few tries before giving up.
      std::string error = StartDevice(/*first=*/false);
      for (int retry = 0; !error.empty() && retry < kRestartRetries && transport_->Connected() &&
                          !cancelled_ && error.find("a different device") == std::string::npos;
           ++retry) {
        std::this_thread::sleep_for(kRestartRetryDelay);
        error = StartDevice(/*first=*/false);
      }
      if (!error.empty()) {
        if (!transport_->Connected() || cancelled_) continue;  // gone again, or stopping
        SourceFrame failed;
        failed.error = "DP200 after reconnecting: " + error;
        return failed;
      }
      std::lock_guard relock(mutex_);
      ++stats_.restarts;
    }
  }
}

Dp200SourceStats Dp200Source::Stats() const {
  std::lock_guard lock(mutex_);
  Dp200SourceStats stats = stats_;
  stats.assembler = assembler_.Stats();
  return stats;
}

}  // namespace sightline::agent::usb
