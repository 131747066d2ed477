#pragma once
// 8-bit RGB PNG files: the pictures `sightline plot` and `sightline render` write.
#include <string>

#include "core/map_raster.hpp"

namespace sightline::io {

// Writes the image. Returns an empty string on success, otherwise a message naming the file.
std::string WritePngRgb(const std::string& path, const core::RgbImage& image);

}  // namespace sightline::io
