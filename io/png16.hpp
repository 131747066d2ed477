#pragma once
// 16-bit grayscale PNG files, the storage of range and intensity frames (TUM / 7-Scenes style).
#include <cstdint>
#include <string>
#include <vector>

namespace sightline::io {

struct Image16 {
  int width = 0;
  int height = 0;
  std::vector<uint16_t> pixels;  // row-major, width*height raw sensor units

  uint16_t At(int u, int v) const { return pixels[static_cast<size_t>(v) * width + u]; }
};

// An image or, when `error` is non-empty, a message naming the file and what was wrong.
struct Png16ReadResult {
  Image16 image;
  std::string error;
  bool ok() const { return error.empty(); }
};

// The largest image ReadPng16 accepts, checked on the header before any allocation: as many pixels
// as the largest camera (4096x4096). A header claiming more is refused, whatever its data.
inline constexpr int64_t kMaxPng16Pixels = int64_t{4096} * 4096;

// Reads a grayscale PNG: 16-bit values as stored; 1/2/4/8-bit gray keep their raw values
// (0..255, not rescaled). Colour, palette and gray+alpha images are rejected with an error, and
// so are images of more than kMaxPng16Pixels pixels.
Png16ReadResult ReadPng16(const std::string& path);

// Writes a 16-bit grayscale PNG. Returns an empty string on success, otherwise a message
// naming the file. Precondition checked: pixels.size() == width*height, both >= 1.
std::string WritePng16(const std::string& path, const Image16& image);

}  // namespace sightline::io
