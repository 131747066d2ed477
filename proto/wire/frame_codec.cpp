#include "proto/wire/frame_codec.hpp"

#include <zstd.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <vector>

#include "proto/wire/crc32c.hpp"

namespace sightline::wire {
namespace {

static_assert(std::endian::native == std::endian::little, "the wire format is little-endian");

// gRPC status codes used here (grpc::StatusCode without the gRPC dependency in this header).
constexpr int kInvalidArgument = 3;
constexpr int kDataLoss = 15;

std::string PackFloats(const std::vector<float>& values, bool compress) {
  const size_t bytes = values.size() * sizeof(float);
  if (!compress) return std::string(reinterpret_cast<const char*>(values.data()), bytes);
  std::string out(ZSTD_compressBound(bytes), '\0');
  const size_t n = ZSTD_compress(out.data(), out.size(), values.data(), bytes, 1);
  out.resize(ZSTD_isError(n) ? 0 : n);  // compressing into its bound cannot fail
  return out;
}

// Unpacks exactly `count` floats; an error message otherwise.
std::string UnpackFloats(const std::string& payload, v1::FrameEncoding encoding, size_t count,
                         const char* what, std::vector<float>* out) {
  const size_t bytes = count * sizeof(float);
  out->resize(count);
  if (encoding == v1::FRAME_ENCODING_F32_RAW) {
    if (payload.size() != bytes)
      return std::string(what) + " has " + std::to_string(payload.size()) + " bytes, expected " +
             std::to_string(bytes);
    std::memcpy(out->data(), payload.data(), bytes);
    return "";
  }
  const unsigned long long declared = ZSTD_getFrameContentSize(payload.data(), payload.size());
  if (declared == ZSTD_CONTENTSIZE_ERROR) return std::string(what) + " is not a zstd frame";
  if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared != bytes)
    return std::string(what) + " decompresses to " + std::to_string(declared) +
           " bytes, expected " + std::to_string(bytes);
  const size_t n = ZSTD_decompress(out->data(), bytes, payload.data(), payload.size());
  if (ZSTD_isError(n))
    return std::string(what) + " is corrupt (zstd: " + ZSTD_getErrorName(n) + ")";
  if (n != bytes)
    return std::string(what) + " decompresses to " + std::to_string(n) + " bytes, expected " +
           std::to_string(bytes);
  return "";
}

}  // namespace

uint32_t FrameChecksum(const core::RangeImage& image) {
  uint32_t crc = Crc32c(image.range_m.data(), image.range_m.size() * sizeof(float));
  return Crc32c(image.intensity.data(), image.intensity.size() * sizeof(float), crc);
}

v1::Frame EncodeFrame(const core::RangeImage& image, uint64_t seq, bool compress) {
  v1::Frame frame;
  frame.set_seq(seq);
  frame.set_capture_time_ns(image.t_capture_ns);
  frame.set_width(static_cast<uint32_t>(image.width));
  frame.set_height(static_cast<uint32_t>(image.height));
  frame.set_encoding(compress ? v1::FRAME_ENCODING_F32_ZSTD : v1::FRAME_ENCODING_F32_RAW);
  frame.set_range(PackFloats(image.range_m, compress));
  if (image.HasIntensity()) frame.set_intensity(PackFloats(image.intensity, compress));
  frame.set_crc32c(FrameChecksum(image));
  return frame;
}

FrameError DecodeFrame(const v1::Frame& frame, const core::CameraModel& camera,
                       core::RangeImage* out) {
  const auto invalid = [](std::string message) { return FrameError{kInvalidArgument, message}; };
  if (frame.seq() == 0) return invalid("seq must start at 1");
  if (frame.width() == 0 || frame.height() == 0 || frame.width() > kMaxFrameDimension ||
      frame.height() > kMaxFrameDimension ||
      static_cast<int64_t>(frame.width()) * frame.height() > kMaxFramePixels)
    return invalid("absurd frame size " + std::to_string(frame.width()) + "x" +
                   std::to_string(frame.height()));
  if (static_cast<int>(frame.width()) != camera.width ||
      static_cast<int>(frame.height()) != camera.height)
    return invalid("frame is " + std::to_string(frame.width()) + "x" +
                   std::to_string(frame.height()) + ", the session's camera is " +
                   std::to_string(camera.width) + "x" + std::to_string(camera.height));
  if (frame.encoding() != v1::FRAME_ENCODING_F32_RAW &&
      frame.encoding() != v1::FRAME_ENCODING_F32_ZSTD)
    return invalid("unknown frame encoding " + std::to_string(frame.encoding()));

  core::RangeImage image;
  image.width = camera.width;
  image.height = camera.height;
  image.t_capture_ns = frame.capture_time_ns();
  const size_t count = static_cast<size_t>(camera.width) * camera.height;
  std::string error = UnpackFloats(frame.range(), frame.encoding(), count, "range", &image.range_m);
  if (error.empty() && !frame.intensity().empty())
    error = UnpackFloats(frame.intensity(), frame.encoding(), count, "intensity", &image.intensity);
  if (!error.empty()) return invalid(error);
  if (FrameChecksum(image) != frame.crc32c())
    return FrameError{kDataLoss, "checksum mismatch: the payload was damaged in transit"};
  for (float r : image.range_m)
    if (!std::isnan(r) && !(r >= 0.0f && std::isfinite(r)))
      return invalid("range values must be >= 0 and finite, or NaN for invalid");
  for (float i : image.intensity)
    if (!std::isfinite(i)) return invalid("intensity values must be finite");
  *out = std::move(image);
  return {};
}

}  // namespace sightline::wire
