// Frames as Ingest.Stream receives them: bytes -> v1::Frame -> wire::DecodeFrame against the
// session's camera. Input: [camera width byte][camera height byte][serialized v1.Frame].
// Checks: a refusal is INVALID_ARGUMENT or DATA_LOSS with a message; an accepted frame has exactly
// the header's and the camera's size, its CRC, only allowed values, and survives a re-encode
// (raw and zstd) bit for bit.
#include <cmath>
#include <cstring>

#include "fuzz/fuzz_support.hpp"
#include "proto/wire/frame_codec.hpp"

namespace {

using namespace sightline;

bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) return false;
  return a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  core::CameraModel camera;
  camera.width = 1 + data[0] % 64;
  camera.height = 1 + data[1] % 48;
  v1::Frame frame;
  if (!frame.ParseFromArray(data + 2, static_cast<int>(size - 2))) return 0;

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
