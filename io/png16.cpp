#include "io/png16.hpp"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <memory>

#include "io/png_codec.hpp"

namespace sightline::io {
namespace {

// Everything between setjmp and the end lives in this function and holds only trivially
// destructible locals; the outputs are written through pointers owned by the caller.
// Returns an empty string on success, otherwise the reason (without the file name).
std::string DecodeGray(std::FILE* file, int* width, int* height, std::vector<uint16_t>* pixels,
                       std::vector<png_bytep>* rows) {
  PngErrorState state;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state, OnPngError, OnPngWarning);
  if (!png) return "out of memory";
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return "out of memory";
  }
  const char* failure = nullptr;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return state.message[0] ? state.message : "corrupt PNG";
  }
  png_init_io(png, file);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info);
  const png_uint_32 h = png_get_image_height(png, info);
  const int color_type = png_get_color_type(png, info);
  const int bit_depth = png_get_bit_depth(png, info);
  if (color_type != PNG_COLOR_TYPE_GRAY) {
    failure = color_type == PNG_COLOR_TYPE_GRAY_ALPHA
                  ? "gray+alpha PNG, expected plain grayscale"
                  : "colour PNG, expected 8- or 16-bit grayscale";
  } else if (w == 0 || h == 0 || w > 65535 || h > 65535) {
    failure = "image size out of range";
  } else if (static_cast<int64_t>(w) * h > kMaxPng16Pixels) {
    // A 60-byte file may claim 65535x65535: refused before the 8 GB it would take (found by
    // fuzz/fuzz_png16).
    failure = "image too large (more than 4096x4096 pixels)";
  }
  if (failure) {
    png_destroy_read_struct(&png, &info, nullptr);
    return failure;
  }
  if (bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (bit_depth == 16) png_set_swap(png);  // PNG is big-endian; we want host uint16
  png_set_interlace_handling(png);
  png_read_update_info(png, info);

  *width = static_cast<int>(w);
  *height = static_cast<int>(h);
  pixels->assign(static_cast<size_t>(w) * h, 0);
  rows->resize(h);
  for (png_uint_32 y = 0; y < h; ++y)
    (*rows)[y] = reinterpret_cast<png_bytep>(pixels->data() + static_cast<size_t>(y) * w);
  png_read_image(png, rows->data());
  if (bit_depth <= 8) {
    // 8-bit rows were decoded into the front half of each uint16 row: widen from the back so
    // nothing is overwritten before it is read.
    for (png_uint_32 y = 0; y < h; ++y) {
      uint16_t* row = pixels->data() + static_cast<size_t>(y) * w;
      const uint8_t* bytes = reinterpret_cast<const uint8_t*>(row);
      for (png_uint_32 x = w; x-- > 0;) row[x] = bytes[x];
    }
  }
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return {};
}

}  // namespace

Png16ReadResult ReadPng16(const std::string& path) {
  Png16ReadResult result;
  FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) {
    result.error = path + ": cannot open for reading";
    return result;
  }
  unsigned char signature[8] = {0};
  if (std::fread(signature, 1, 8, file.get()) != 8 || png_sig_cmp(signature, 0, 8) != 0) {
    result.error = path + ": not a PNG file";
    return result;
  }
  std::rewind(file.get());
  std::vector<png_bytep> rows;
  const std::string reason = DecodeGray(file.get(), &result.image.width, &result.image.height,
                                        &result.image.pixels, &rows);
  if (!reason.empty()) {
    result.image = {};
    result.error = path + ": " + reason;
  }
  return result;
}

std::string WritePng16(const std::string& path, const Image16& image) {
  if (image.width < 1 || image.height < 1 ||
      image.pixels.size() != static_cast<size_t>(image.width) * image.height)
    return path + ": image size does not match its pixel count";
  // PNG is big-endian: a swapped copy keeps the caller's image const.
  std::vector<uint16_t> swapped(image.pixels.size());
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    const uint16_t v = image.pixels[i];
    uint8_t* b = reinterpret_cast<uint8_t*>(&swapped[i]);
    b[0] = static_cast<uint8_t>(v >> 8);
    b[1] = static_cast<uint8_t>(v & 0xff);
  }
  std::vector<png_bytep> rows(static_cast<size_t>(image.height));
  for (int y = 0; y < image.height; ++y)
    rows[y] = reinterpret_cast<png_bytep>(swapped.data() + static_cast<size_t>(y) * image.width);
  return WritePngRows(path, image.width, image.height, 16, PNG_COLOR_TYPE_GRAY, rows);
}

}  // namespace sightline::io
