#pragma once
// A DP200 as our protocol (robot_agent/usb/dp200_protocol.hpp) defines it, for the tests: it
// answers control requests (unknown ones stall) and makes frames with known pixels, so a test
// can check every metre that comes out. Used behind FakeTransport and behind umockdev.
#include <cmath>
#include <cstdint>
#include <vector>

#include "robot_agent/usb/dp200_protocol.hpp"
#include "robot_agent/usb/usb_transport.hpp"

namespace sightline::agent::usb::testing {

struct TestDp200 {
  Dp200DeviceInfo info{kDp200ProtocolVersion,
                       /*width=*/8,
                       /*height=*/6,
                       /*fov_h_microrad=*/960'000,
                       /*fov_v_microrad=*/720'000,
                       "TEST0001"};
  Dp200Settings settings;  // what the host set
  bool streaming = false;
  int control_requests = 0;

  ControlInResult Handle(const ControlRequest& r) {
    ++control_requests;
    ControlInResult out;
    const auto arg = DecodeU32Payload(r.data);
    const auto request = static_cast<Dp200Request>(r.request);
    if (r.request_type == kVendorOut) {
      // Set requests carry one u32; start and stop carry nothing.
      if (request == Dp200Request::kStartStreaming && r.data.empty()) {
        streaming = true;
        return out;
      }
      if (request == Dp200Request::kStopStreaming && r.data.empty()) {
        streaming = false;
        return out;
      }
      uint32_t* field = request == Dp200Request::kSetModulationFrequency
                            ? &settings.modulation_frequency_hz
                        : request == Dp200Request::kSetShutterTime ? &settings.shutter_time_us
                        : request == Dp200Request::kSetCmrCount    ? &settings.cmr_count
                                                                   : nullptr;
      if (field && arg) {
        const uint32_t before = *field;
        *field = *arg;
        if (ValidateSettings(settings).empty()) return out;
        *field = before;  // out of the device's limits: refused with a stall
      }
    } else if (r.request_type == kVendorIn) {
      if (request == Dp200Request::kGetDeviceInfo) {
        out.data = EncodeDeviceInfo(info);
        return out;
      }
      if (request == Dp200Request::kGetSettings) {
        out.data = EncodeSettings(settings);
        return out;
      }
    }
    out.result = {UsbStatus::kStall, "LIBUSB_ERROR_PIPE (test device)"};
    return out;
  }

  // Pixel i of frame `counter`: every 7th invalid, else a raw range and intensity from i.
  static uint16_t RawRange(size_t i, uint32_t counter) {
    return i % 7 == 3 ? kRawRangeInvalid : static_cast<uint16_t>((i * 977 + counter * 31) % 60000);
  }
  static uint16_t RawIntensity(size_t i) { return static_cast<uint16_t>(100 + 3 * i); }

  std::vector<uint8_t> Payload(uint32_t counter) const {
    std::vector<uint8_t> payload;
    const size_t pixels = static_cast<size_t>(info.width) * info.height;
    for (size_t i = 0; i < pixels; ++i) {
      const uint16_t r = RawRange(i, counter), a = RawIntensity(i);
      payload.insert(payload.end(), {static_cast<uint8_t>(r), static_cast<uint8_t>(r >> 8),
                                     static_cast<uint8_t>(a), static_cast<uint8_t>(a >> 8)});
    }
    return payload;
  }

  // A whole frame (header + payload) as the device puts it on the bulk endpoint.
  std::vector<uint8_t> Frame(uint32_t counter) const {
    FrameHeader h;
    h.counter = counter;
    h.timestamp_us = 1'000'000 + 33'333ull * counter;
    h.width = info.width;
    h.height = info.height;
    h.modulation_frequency_hz = settings.modulation_frequency_hz;
    return EncodeFrame(h, Payload(counter));
  }

  // The range in metres pixel i of frame `counter` must come out as (NaN when invalid).
  double ExpectedRangeM(size_t i, uint32_t counter) const {
    const uint16_t raw = RawRange(i, counter);
    if (raw == kRawRangeInvalid) return std::nan("");
    return raw / 65536.0 * UnambiguousRangeM(settings.modulation_frequency_hz);
  }
};

}  // namespace sightline::agent::usb::testing
