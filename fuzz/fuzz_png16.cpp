// The 16-bit PNG reader (range and intensity frames of dataset folders): io::ReadPng16 on an
// in-memory file. Input: [flags byte][PNG file]. With flags bit 0 set, the harness first rewrites
// every chunk's CRC, so mutations reach libpng's decoder instead of its checksum test.
// Checks: an image that reads has 1..65535 columns and rows and exactly width*height pixels, and
// writes and reads back unchanged.
#include <zlib.h>

#include <string>

#include "fuzz/fuzz_support.hpp"
#include "io/png16.hpp"

using namespace sightline;

namespace {

uint32_t LoadBigEndian(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}

// Recomputes the CRC of every complete chunk after the 8-byte signature.
void FixChunkCrcs(std::string* png) {
  auto* bytes = reinterpret_cast<unsigned char*>(png->data());
  size_t at = 8;
  while (at + 12 <= png->size()) {
    const uint64_t length = LoadBigEndian(bytes + at);
    if (length > png->size() - at - 12) break;
    const uLong crc = crc32(0, bytes + at + 4, static_cast<uInt>(length + 4));
    unsigned char* out = bytes + at + 8 + length;
    out[0] = static_cast<unsigned char>(crc >> 24);
    out[1] = static_cast<unsigned char>(crc >> 16);
    out[2] = static_cast<unsigned char>(crc >> 8);
    out[3] = static_cast<unsigned char>(crc);
    at += 12 + length;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static fuzz::MemFile file("png16");
  static fuzz::MemFile copy("png16-copy");
  std::string png(reinterpret_cast<const char*>(data + 1), size - 1);
  if (data[0] & 1) FixChunkCrcs(&png);
  file.Write(png.data(), png.size());

  const io::Png16ReadResult read = io::ReadPng16(file.Path());
  if (!read.ok()) {
    FUZZ_CHECK(read.error.find(file.Path()) != std::string::npos);  // errors name the file
    return 0;
  }
  const io::Image16& image = read.image;
  FUZZ_CHECK(image.width >= 1 && image.width <= 65535);
  FUZZ_CHECK(image.height >= 1 && image.height <= 65535);
  FUZZ_CHECK(image.pixels.size() == static_cast<size_t>(image.width) * image.height);

  FUZZ_CHECK(io::WritePng16(copy.Path(), image).empty());
  const io::Png16ReadResult again = io::ReadPng16(copy.Path());
  FUZZ_CHECK(again.ok());
  FUZZ_CHECK(again.image.width == image.width && again.image.height == image.height);
  FUZZ_CHECK(again.image.pixels == image.pixels);
  return 0;
}
