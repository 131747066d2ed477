// Frames as Ingest.Stream receives them: bytes -> v1::Frame -> wire::DecodeFrame against the
// session's camera. Input: [flags | camera width - 1][camera height byte][serialized v1.Frame].
// With flag 0x80 the harness first sets the frame's CRC to that of its payload (raw, or
// zstd-decoded when that works), so mutated payloads get past the checksum to the value checks;
// without it the checksum test itself is fuzzed.
// Checks: a refusal is INVALID_ARGUMENT or DATA_LOSS with a message; an accepted frame has exactly
// the header's and the camera's size, its CRC, only allowed values, and survives a re-encode
// (raw and zstd) bit for bit.
#include <zstd.h>

#include <cmath>
#include <cstring>

#include "fuzz/fuzz_support.hpp"
#include "proto/wire/crc32c.hpp"
#include "proto/wire/frame_codec.hpp"

namespace {

using namespace sightline;

bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) return false;
  return a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// The payload's pixel bytes as the decoder will see them; empty when it cannot tell.
std::string Decoded(const std::string& payload, v1::FrameEncoding encoding, size_t bytes) {
  if (encoding == v1::FRAME_ENCODING_F32_RAW) return payload;
  std::string out(bytes, '\0');
  const size_t n = ZSTD_decompress(out.data(), out.size(), payload.data(), payload.size());
  if (ZSTD_isError(n) || n != bytes) return {};
  return out;
}

void SetCrcOfPayload(const core::CameraModel& camera, v1::Frame* frame) {
  const size_t bytes = static_cast<size_t>(camera.width) * camera.height * sizeof(float);
  const std::string range = Decoded(frame->range(), frame->encoding(), bytes);
  const std::string intensity =
      frame->intensity().empty() ? "" : Decoded(frame->intensity(), frame->encoding(), bytes);
  frame->set_crc32c(
      wire::Crc32c(intensity.data(), intensity.size(), wire::Crc32c(range.data(), range.size())));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  core::CameraModel camera;
  camera.width = 1 + (data[0] & 0x3f);
  camera.height = 1 + data[1] % 48;
  v1::Frame frame;
  if (!frame.ParseFromArray(data + 2, static_cast<int>(size - 2))) return 0;
  if (data[0] & 0x80) SetCrcOfPayload(camera, &frame);

  core::RangeImage image;
  const wire::FrameError error = wire::DecodeFrame(frame, camera, &image);
  if (!error.ok()) {
    FUZZ_CHECK(error.code == 3 || error.code == 15);
    FUZZ_CHECK(!error.message.empty());
    FUZZ_CHECK(image.range_m.empty());  // nothing written on refusal
    return 0;
  }
  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  FUZZ_CHECK(frame.seq() >= 1);
  FUZZ_CHECK(image.width == camera.width && image.height == camera.height);
  FUZZ_CHECK(frame.width() == static_cast<uint32_t>(camera.width));
  FUZZ_CHECK(frame.height() == static_cast<uint32_t>(camera.height));
  FUZZ_CHECK(image.range_m.size() == pixels);
  FUZZ_CHECK(image.intensity.empty() || image.intensity.size() == pixels);
  FUZZ_CHECK(image.intensity.empty() == frame.intensity().empty());
  FUZZ_CHECK(image.t_capture_ns == frame.capture_time_ns());
  FUZZ_CHECK(wire::FrameChecksum(image) == frame.crc32c());
  for (float r : image.range_m) FUZZ_CHECK(std::isnan(r) || (std::isfinite(r) && r >= 0));
  for (float i : image.intensity) FUZZ_CHECK(std::isfinite(i));

  for (bool compress : {false, true}) {
    const v1::Frame again = wire::EncodeFrame(image, frame.seq(), compress);
    core::RangeImage decoded;
    const wire::FrameError e = wire::DecodeFrame(again, camera, &decoded);
    FUZZ_CHECK(e.ok());
    FUZZ_CHECK(SameBits(decoded.range_m, image.range_m));
    FUZZ_CHECK(SameBits(decoded.intensity, image.intensity));
  }
  return 0;
}
