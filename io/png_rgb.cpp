#include "io/png_rgb.hpp"

#include "io/png_codec.hpp"

namespace sightline::io {

std::string WritePngRgb(const std::string& path, const core::RgbImage& image) {
  if (image.width < 1 || image.height < 1 ||
      image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3)
    return path + ": image size does not match its pixel count";
  std::vector<png_bytep> rows(static_cast<size_t>(image.height));
  for (int y = 0; y < image.height; ++y)
    rows[y] = const_cast<png_bytep>(image.rgb.data() + static_cast<size_t>(y) * image.width * 3);
  return WritePngRows(path, image.width, image.height, 8, PNG_COLOR_TYPE_RGB, rows);
}

}  // namespace sightline::io
