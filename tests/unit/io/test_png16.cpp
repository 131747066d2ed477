#include <gtest/gtest.h>
#include <png.h>
#include <stdlib.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "io/png16.hpp"

namespace sightline::io {
namespace {

class Png16Test : public ::testing::Test {
 protected:
  void SetUp() override {
    char dir_template[] = "/tmp/sightline_png16_XXXXXX";
    ASSERT_NE(mkdtemp(dir_template), nullptr);
    dir_ = dir_template;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // Writes a PNG of any type with libpng directly, independent of the code under test.
  void WriteRawPng(const std::string& path, int width, int height, int bit_depth, int color_type,
                   const std::vector<unsigned char>& bytes) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    png_init_io(png, f);
    png_set_IHDR(png, info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (color_type == PNG_COLOR_TYPE_PALETTE) {
      png_color palette[2] = {{0, 0, 0}, {255, 0, 0}};
      png_set_PLTE(png, info, palette, 2);
    }
    png_write_info(png, info);
    const size_t stride = bytes.size() / height;
    for (int y = 0; y < height; ++y)
      png_write_row(png, const_cast<png_bytep>(bytes.data() + y * stride));
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
  }

  std::filesystem::path dir_;
};

TEST_F(Png16Test, SixteenBitRoundTripsEveryValue) {
  Image16 image{256, 256, {}};
  for (int i = 0; i < 65536; ++i) image.pixels.push_back(static_cast<uint16_t>(i * 40503u));
  ASSERT_EQ(WritePng16(Path("all.png"), image), "");
  const Png16ReadResult read = ReadPng16(Path("all.png"));
  ASSERT_TRUE(read.ok()) << read.error;
  EXPECT_EQ(read.image.width, 256);
  EXPECT_EQ(read.image.height, 256);
  EXPECT_EQ(read.image.pixels, image.pixels);  // lossless format: exact
}

TEST_F(Png16Test, NonSquareImageKeepsRowOrder) {
  Image16 image{3, 2, {1, 2, 3, 400, 500, 65535}};
  ASSERT_EQ(WritePng16(Path("small.png"), image), "");
  const Png16ReadResult read = ReadPng16(Path("small.png"));
  ASSERT_TRUE(read.ok()) << read.error;
  EXPECT_EQ(read.image.width, 3);
  EXPECT_EQ(read.image.height, 2);
  EXPECT_EQ(read.image.At(0, 1), 400);
  EXPECT_EQ(read.image.pixels, image.pixels);
}

TEST_F(Png16Test, ReadsSixteenBitFileWrittenByLibpngBigEndian) {
  // Raw PNG bytes are big-endian: 0x0102 = 258, 0xfffe = 65534.
  WriteRawPng(Path("be.png"), 2, 1, 16, PNG_COLOR_TYPE_GRAY, {0x01, 0x02, 0xff, 0xfe});
  const Png16ReadResult read = ReadPng16(Path("be.png"));
  ASSERT_TRUE(read.ok()) << read.error;
  EXPECT_EQ(read.image.pixels, (std::vector<uint16_t>{258, 65534}));
}

TEST_F(Png16Test, EightBitGrayKeepsRawValues) {
  WriteRawPng(Path("gray8.png"), 3, 2, 8, PNG_COLOR_TYPE_GRAY, {0, 1, 2, 128, 254, 255});
  const Png16ReadResult read = ReadPng16(Path("gray8.png"));
  ASSERT_TRUE(read.ok()) << read.error;
  EXPECT_EQ(read.image.pixels, (std::vector<uint16_t>{0, 1, 2, 128, 254, 255}));
}

TEST_F(Png16Test, ColourAndBadFilesAreClearErrorsNamingTheFile) {
  WriteRawPng(Path("rgb.png"), 1, 1, 8, PNG_COLOR_TYPE_RGB, {1, 2, 3});
  WriteRawPng(Path("palette.png"), 2, 1, 8, PNG_COLOR_TYPE_PALETTE, {0, 1});
  WriteRawPng(Path("gray_alpha.png"), 1, 1, 8, PNG_COLOR_TYPE_GRAY_ALPHA, {1, 2});
  std::ofstream(Path("text.png")) << "not a png at all";
  {
    // A valid header followed by nothing: libpng's own error must come back, not a crash.
    Image16 image{64, 64, std::vector<uint16_t>(64 * 64, 7)};
    ASSERT_EQ(WritePng16(Path("full.png"), image), "");
    std::filesystem::resize_file(Path("full.png"), 60);
  }
  const std::pair<std::string, std::string> cases[] = {
      {"rgb.png", "colour"},     {"palette.png", "colour"},      {"gray_alpha.png", "gray+alpha"},
      {"text.png", "not a PNG"}, {"missing.png", "cannot open"}, {"full.png", ""},
  };
  for (const auto& [name, expected] : cases) {
    const Png16ReadResult read = ReadPng16(Path(name));
    EXPECT_FALSE(read.ok()) << name;
    EXPECT_EQ(read.error.rfind(Path(name) + ": ", 0), 0u) << read.error;
    EXPECT_NE(read.error.find(expected), std::string::npos) << read.error;
    EXPECT_TRUE(read.image.pixels.empty());
  }
}

// Regression (fuzz/fuzz_png16, fuzz/corpus/fuzz_png16/regression-huge-header): a file of a few
// bytes whose header claims 65535x65535 (or 9988x61190) pixels made the reader allocate 8 GB
// (1.2 GB) before libpng found the data missing. Refused now before any allocation.
TEST_F(Png16Test, HeaderClaimingHugeImageIsRefusedBeforeAllocating) {
  for (const auto& [w, h] :
       {std::pair{4097, 4096}, std::pair{9988, 61190}, std::pair{65535, 65535}}) {
    std::FILE* f = std::fopen(Path("huge.png").c_str(), "wb");
    ASSERT_NE(f, nullptr);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    png_init_io(png, f);
    png_set_IHDR(png, info, w, h, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    png_byte idat[] = {0x78, 0x9c, 0x03, 0x00};  // a few bytes of zlib stream, no image data
    png_write_chunk(png, reinterpret_cast<png_const_bytep>("IDAT"), idat, sizeof idat);
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    const Png16ReadResult read = ReadPng16(Path("huge.png"));
    ASSERT_FALSE(read.ok()) << w << "x" << h;
    EXPECT_NE(read.error.find("too large"), std::string::npos) << read.error;
    EXPECT_TRUE(read.image.pixels.empty());
  }
}

TEST_F(Png16Test, WriteErrors) {
  EXPECT_NE(WritePng16(Path("bad.png"), Image16{2, 2, {1, 2, 3}}).find("pixel count"),
            std::string::npos);
  EXPECT_NE(WritePng16(Path("no/such/dir/x.png"), Image16{1, 1, {1}}).find("cannot open"),
            std::string::npos);
}

}  // namespace
}  // namespace sightline::io
