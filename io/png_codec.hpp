#pragma once
// What the PNG readers and writers share: libpng's error handling (it reports by longjmp) and
// one function that writes prepared rows. Internal to io/.
#include <png.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace sightline::io {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

// libpng's error message is copied here (a plain char buffer: nothing with a destructor may live
// between setjmp and longjmp).
struct PngErrorState {
  char message[256] = {0};
};

void OnPngError(png_structp png, png_const_charp message);
void OnPngWarning(png_structp png, png_const_charp message);  // benign: ignored

// Writes a PNG of `rows` (already in PNG byte order) to `path`. "" on success, otherwise a
// message naming the file.
std::string WritePngRows(const std::string& path, int width, int height, int bit_depth,
                         int color_type, const std::vector<png_bytep>& rows);

}  // namespace sightline::io
