#include "io/png_codec.hpp"

#include <csetjmp>

namespace sightline::io {
namespace {

// Everything between setjmp and the end lives in this function and holds only trivially
// destructible locals. Returns "" on success, otherwise the reason (without the file name).
std::string EncodeRows(std::FILE* file, int width, int height, int bit_depth, int color_type,
                       png_bytep const* rows) {
  PngErrorState state;
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, OnPngError, OnPngWarning);
  if (!png) return "out of memory";
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    return "out of memory";
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return state.message[0] ? state.message : "PNG encoding failed";
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_write_image(png, const_cast<png_bytepp>(rows));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return {};
}

}  // namespace

void OnPngError(png_structp png, png_const_charp message) {
  auto* state = static_cast<PngErrorState*>(png_get_error_ptr(png));
  std::snprintf(state->message, sizeof(state->message), "%s", message);
  png_longjmp(png, 1);
}

void OnPngWarning(png_structp, png_const_charp) {}

std::string WritePngRows(const std::string& path, int width, int height, int bit_depth,
                         int color_type, const std::vector<png_bytep>& rows) {
  FilePtr file(std::fopen(path.c_str(), "wb"));
  if (!file) return path + ": cannot open for writing";
  std::string reason = EncodeRows(file.get(), width, height, bit_depth, color_type, rows.data());
  if (reason.empty() && std::fclose(file.release()) != 0) reason = "write failed (disk full?)";
  return reason.empty() ? std::string() : path + ": " + reason;
}

}  // namespace sightline::io
