// The DP200 protocol module: every control request and reply, and the frame header, encoded and
// decoded back; malformed input refused.
#include <gtest/gtest.h>

#include "robot_agent/usb/dp200_protocol.hpp"

namespace sightline::agent::usb {
namespace {

TEST(Dp200Protocol, SetRequestsCarryTheirValueLittleEndian) {
  const ControlRequest f = EncodeSetModulationFrequency(44'000'000);
  EXPECT_EQ(f.request_type, kVendorOut);
  EXPECT_EQ(f.request, static_cast<uint8_t>(Dp200Request::kSetModulationFrequency));
  EXPECT_EQ(f.index, kDp200Interface);
  ASSERT_EQ(f.length, 4);
  EXPECT_EQ(f.data, (std::vector<uint8_t>{0x00, 0x63, 0x9f, 0x02}));  // 44e6 = 0x029f6300
  EXPECT_EQ(DecodeU32Payload(f.data), 44'000'000u);
  EXPECT_EQ(DecodeU32Payload(EncodeSetShutterTime(2500).data), 2500u);
  EXPECT_EQ(DecodeU32Payload(EncodeSetCmrCount(7).data), 7u);
  EXPECT_EQ(EncodeSetShutterTime(1).request, static_cast<uint8_t>(Dp200Request::kSetShutterTime));
  EXPECT_EQ(EncodeSetCmrCount(1).request, static_cast<uint8_t>(Dp200Request::kSetCmrCount));
  EXPECT_FALSE(DecodeU32Payload(std::vector<uint8_t>{1, 2, 3}));
  EXPECT_TRUE(EncodeStartStreaming().data.empty());
  EXPECT_EQ(EncodeStopStreaming().request, static_cast<uint8_t>(Dp200Request::kStopStreaming));
}

TEST(Dp200Protocol, ReadRequestsAskForTheReplySize) {
  const ControlRequest info = EncodeGetDeviceInfo();
  EXPECT_EQ(info.request_type, kVendorIn);
  EXPECT_EQ(info.length, kDeviceInfoSize);
  EXPECT_EQ(EncodeGetSettings().length, kSettingsSize);
}

TEST(Dp200Protocol, DeviceInfoRoundTrips) {
  const Dp200DeviceInfo info{kDp200ProtocolVersion, 64, 48, 960'000, 720'000, "DP200-0042"};
  const std::vector<uint8_t> bytes = EncodeDeviceInfo(info);
  ASSERT_EQ(bytes.size(), kDeviceInfoSize);
  const auto back = DecodeDeviceInfo(bytes);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->protocol_version, info.protocol_version);
  EXPECT_EQ(back->width, 64);
  EXPECT_EQ(back->height, 48);
  EXPECT_EQ(back->fov_h_microrad, 960'000u);
  EXPECT_EQ(back->fov_v_microrad, 720'000u);
  EXPECT_EQ(back->serial, "DP200-0042");
  // A full-length serial has no terminator and still round-trips.
  Dp200DeviceInfo full = info;
  full.serial = "ABCDEFGHIJKLMNOP";
  EXPECT_EQ(DecodeDeviceInfo(EncodeDeviceInfo(full))->serial, full.serial);
}

TEST(Dp200Protocol, MalformedDeviceInfoIsRefused) {
  const Dp200DeviceInfo info{kDp200ProtocolVersion, 64, 64, 960'000, 960'000, "S1"};
  std::vector<uint8_t> bytes = EncodeDeviceInfo(info);
  EXPECT_FALSE(DecodeDeviceInfo(std::span(bytes).first(kDeviceInfoSize - 1)));
  std::vector<uint8_t> control_char = bytes;
  control_char[16] = 0x07;  // serial must be printable
  EXPECT_FALSE(DecodeDeviceInfo(control_char));
  std::vector<uint8_t> zero_width = bytes;
  zero_width[2] = zero_width[3] = 0;
  EXPECT_FALSE(DecodeDeviceInfo(zero_width));
  std::vector<uint8_t> zero_fov = bytes;
  std::fill(zero_fov.begin() + 8, zero_fov.begin() + 12, 0);
  EXPECT_FALSE(DecodeDeviceInfo(zero_fov));
}

TEST(Dp200Protocol, SettingsRoundTripAndAreValidated) {
  const Dp200Settings s{30'000'000, 1500, 3};
  const auto back = DecodeSettings(EncodeSettings(s));
  ASSERT_TRUE(back);
  EXPECT_EQ(back->modulation_frequency_hz, s.modulation_frequency_hz);
  EXPECT_EQ(back->shutter_time_us, s.shutter_time_us);
  EXPECT_EQ(back->cmr_count, s.cmr_count);
  EXPECT_FALSE(DecodeSettings(std::vector<uint8_t>(kSettingsSize + 1)));
  EXPECT_EQ(ValidateSettings(s), "");
  EXPECT_NE(ValidateSettings({500'000, 1000, 1}), "");
  EXPECT_NE(ValidateSettings({20'000'000, 0, 1}), "");
  EXPECT_NE(ValidateSettings({20'000'000, 1000, kMaxCmrCount + 1}), "");
}

TEST(Dp200Protocol, UnambiguousRangeIsHalfTheModulationWavelength) {
  EXPECT_NEAR(UnambiguousRangeM(20'000'000), 7.4948, 1e-4);  // c / (2 * 20 MHz)
  EXPECT_NEAR(UnambiguousRangeM(44'000'000), 3.4067, 1e-4);
}

TEST(Dp200Protocol, FrameHeaderRoundTripsWithItsCrc) {
  FrameHeader h;
  h.counter = 0xfffffffe;
  h.timestamp_us = 0x0123456789abcdefull;
  h.width = 3;
  h.height = 2;
  h.modulation_frequency_hz = 20'000'000;
  const std::vector<uint8_t> payload(3 * 2 * kBytesPerPixel, 0x5a);
  const std::vector<uint8_t> frame = EncodeFrame(h, payload);
  ASSERT_EQ(frame.size(), kFrameHeaderSize + payload.size());
  const HeaderDecodeResult decoded = DecodeFrameHeader(frame);
  ASSERT_TRUE(decoded.ok());
  EXPECT_EQ(decoded.header.counter, h.counter);
  EXPECT_EQ(decoded.header.timestamp_us, h.timestamp_us);
  EXPECT_EQ(decoded.header.payload_size, payload.size());
  EXPECT_EQ(decoded.header.width, 3);
  EXPECT_EQ(decoded.header.height, 2);
  EXPECT_EQ(decoded.header.modulation_frequency_hz, h.modulation_frequency_hz);
  const std::span<const uint8_t> bytes(frame);
  EXPECT_EQ(FrameCrc(bytes.first(kFrameHeaderSize), bytes.subspan(kFrameHeaderSize)),
            decoded.header.crc32c);
  // The CRC covers the header too: a changed counter no longer matches.
  std::vector<uint8_t> changed = frame;
  changed[4] ^= 1;
  EXPECT_NE(FrameCrc(std::span(changed).first(kFrameHeaderSize), bytes.subspan(kFrameHeaderSize)),
            decoded.header.crc32c);
}

TEST(Dp200Protocol, BadHeadersAreClassified) {
  FrameHeader h;
  h.width = 2;
  h.height = 2;
  std::vector<uint8_t> frame = EncodeFrame(h, std::vector<uint8_t>(16));
  EXPECT_EQ(DecodeFrameHeader(std::span(frame).first(kFrameHeaderSize - 1)).error,
            HeaderError::kTooShort);
  std::vector<uint8_t> magic = frame;
  magic[0] ^= 0xff;
  EXPECT_EQ(DecodeFrameHeader(magic).error, HeaderError::kBadMagic);
  std::vector<uint8_t> size = frame;
  size[16] = 15;  // payload_size no longer width * height * 4
  EXPECT_EQ(DecodeFrameHeader(size).error, HeaderError::kBadSize);
  std::vector<uint8_t> width = frame;
  width[20] = width[21] = 0;
  EXPECT_EQ(DecodeFrameHeader(width).error, HeaderError::kBadSize);
}

}  // namespace
}  // namespace sightline::agent::usb
