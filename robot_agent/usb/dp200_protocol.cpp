#include "robot_agent/usb/dp200_protocol.hpp"

#include <cstring>

#include "proto/wire/crc32c.hpp"

namespace sightline::agent::usb {
namespace {

constexpr double kSpeedOfLightMps = 299792458.0;
constexpr size_t kCrcOffset = 28;  // the header's crc32c field; bytes before it are covered

void PutU16(std::vector<uint8_t>& out, uint16_t v) {
  out.push_back(static_cast<uint8_t>(v));
  out.push_back(static_cast<uint8_t>(v >> 8));
}
void PutU32(std::vector<uint8_t>& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
void PutU64(std::vector<uint8_t>& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
uint16_t GetU16(std::span<const uint8_t> b, size_t at) {
  return static_cast<uint16_t>(b[at] | (b[at + 1] << 8));
}
uint32_t GetU32(std::span<const uint8_t> b, size_t at) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | b[at + static_cast<size_t>(i)];
  return v;
}
uint64_t GetU64(std::span<const uint8_t> b, size_t at) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | b[at + static_cast<size_t>(i)];
  return v;
}

ControlRequest Out(Dp200Request request, std::vector<uint8_t> data) {
  ControlRequest r;
  r.request_type = kVendorOut;
  r.request = static_cast<uint8_t>(request);
  r.length = static_cast<uint16_t>(data.size());
  r.data = std::move(data);
  return r;
}
ControlRequest SetU32(Dp200Request request, uint32_t value) {
  std::vector<uint8_t> data;
  PutU32(data, value);
  return Out(request, std::move(data));
}
ControlRequest In(Dp200Request request, size_t length) {
  ControlRequest r;
  r.request_type = kVendorIn;
  r.request = static_cast<uint8_t>(request);
  r.length = static_cast<uint16_t>(length);
  return r;
}

}  // namespace

std::string ValidateSettings(const Dp200Settings& s) {
  if (s.modulation_frequency_hz < kMinModulationFrequencyHz ||
      s.modulation_frequency_hz > kMaxModulationFrequencyHz)
    return "modulation frequency " + std::to_string(s.modulation_frequency_hz) +
           " Hz outside 1..200 MHz";
  if (s.shutter_time_us == 0 || s.shutter_time_us > kMaxShutterTimeUs)
    return "shutter time " + std::to_string(s.shutter_time_us) + " us outside 1..1000000";
  if (s.cmr_count > kMaxCmrCount)
    return "CMR count " + std::to_string(s.cmr_count) + " above " + std::to_string(kMaxCmrCount);
  return "";
}

double UnambiguousRangeM(uint32_t modulation_frequency_hz) {
  return kSpeedOfLightMps / (2.0 * modulation_frequency_hz);
}

ControlRequest EncodeSetModulationFrequency(uint32_t hz) {
  return SetU32(Dp200Request::kSetModulationFrequency, hz);
}
ControlRequest EncodeSetShutterTime(uint32_t us) {
  return SetU32(Dp200Request::kSetShutterTime, us);
}
ControlRequest EncodeSetCmrCount(uint32_t count) {
  return SetU32(Dp200Request::kSetCmrCount, count);
}
ControlRequest EncodeStartStreaming() { return Out(Dp200Request::kStartStreaming, {}); }
ControlRequest EncodeStopStreaming() { return Out(Dp200Request::kStopStreaming, {}); }
ControlRequest EncodeGetDeviceInfo() { return In(Dp200Request::kGetDeviceInfo, kDeviceInfoSize); }
ControlRequest EncodeGetSettings() { return In(Dp200Request::kGetSettings, kSettingsSize); }

std::optional<uint32_t> DecodeU32Payload(std::span<const uint8_t> data) {
  if (data.size() != 4) return std::nullopt;
  return GetU32(data, 0);
}

std::vector<uint8_t> EncodeDeviceInfo(const Dp200DeviceInfo& info) {
  std::vector<uint8_t> out;
  PutU16(out, info.protocol_version);
  PutU16(out, info.width);
  PutU16(out, info.height);
  PutU16(out, 0);  // reserved
  PutU32(out, info.fov_h_microrad);
  PutU32(out, info.fov_v_microrad);
  for (size_t i = 0; i < kSerialLength; ++i)
    out.push_back(i < info.serial.size() ? static_cast<uint8_t>(info.serial[i]) : 0);
  return out;
}

std::optional<Dp200DeviceInfo> DecodeDeviceInfo(std::span<const uint8_t> b) {
  if (b.size() != kDeviceInfoSize) return std::nullopt;
  Dp200DeviceInfo info;
  info.protocol_version = GetU16(b, 0);
  info.width = GetU16(b, 2);
  info.height = GetU16(b, 4);
  info.fov_h_microrad = GetU32(b, 8);
  info.fov_v_microrad = GetU32(b, 12);
  info.serial.clear();
  for (size_t i = 0; i < kSerialLength; ++i) {
    const uint8_t c = b[16 + i];
    if (c == 0) break;
    if (c < 0x20 || c > 0x7E) return std::nullopt;
    info.serial.push_back(static_cast<char>(c));
  }
  if (info.width == 0 || info.height == 0 || info.fov_h_microrad == 0 || info.fov_v_microrad == 0)
    return std::nullopt;
  return info;
}

std::vector<uint8_t> EncodeSettings(const Dp200Settings& s) {
  std::vector<uint8_t> out;
  PutU32(out, s.modulation_frequency_hz);
  PutU32(out, s.shutter_time_us);
  PutU32(out, s.cmr_count);
  return out;
}

std::optional<Dp200Settings> DecodeSettings(std::span<const uint8_t> b) {
  if (b.size() != kSettingsSize) return std::nullopt;
  Dp200Settings s;
  s.modulation_frequency_hz = GetU32(b, 0);
  s.shutter_time_us = GetU32(b, 4);
  s.cmr_count = GetU32(b, 8);
  return s;
}

// Layout: u32 magic, u32 counter, u64 timestamp_us, u32 payload_size, u16 width, u16 height,
// u32 modulation_frequency_hz, u32 crc32c (offset 28).
HeaderDecodeResult DecodeFrameHeader(std::span<const uint8_t> b) {
  HeaderDecodeResult result;
  if (b.size() < kFrameHeaderSize) {
    result.error = HeaderError::kTooShort;
    return result;
  }
  if (GetU32(b, 0) != kFrameMagic) {
    result.error = HeaderError::kBadMagic;
    return result;
  }
  FrameHeader& h = result.header;
  h.counter = GetU32(b, 4);
  h.timestamp_us = GetU64(b, 8);
  h.payload_size = GetU32(b, 16);
  h.width = GetU16(b, 20);
  h.height = GetU16(b, 22);
  h.modulation_frequency_hz = GetU32(b, 24);
  h.crc32c = GetU32(b, kCrcOffset);
  if (h.width == 0 || h.height == 0 ||
      static_cast<uint64_t>(h.payload_size) !=
          static_cast<uint64_t>(h.width) * h.height * kBytesPerPixel)
    result.error = HeaderError::kBadSize;
  return result;
}

uint32_t FrameCrc(std::span<const uint8_t> header_bytes, std::span<const uint8_t> payload) {
  const uint32_t crc = wire::Crc32c(header_bytes.data(), kCrcOffset);
  return wire::Crc32c(payload.data(), payload.size(), crc);
}

std::vector<uint8_t> EncodeFrame(FrameHeader h, std::span<const uint8_t> payload) {
  std::vector<uint8_t> out;
  out.reserve(kFrameHeaderSize + payload.size());
  h.payload_size = static_cast<uint32_t>(payload.size());
  PutU32(out, kFrameMagic);
  PutU32(out, h.counter);
  PutU64(out, h.timestamp_us);
  PutU32(out, h.payload_size);
  PutU16(out, h.width);
  PutU16(out, h.height);
  PutU32(out, h.modulation_frequency_hz);
  PutU32(out, FrameCrc(out, payload));
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

}  // namespace sightline::agent::usb
