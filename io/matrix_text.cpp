#include "io/matrix_text.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>

namespace sightline::io {
namespace {

bool IsSeparator(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == ','; }

}  // namespace

MatrixTextResult ParseMatrixText(std::string_view text, size_t count, std::string_view what) {
  MatrixTextResult result;
  size_t i = 0;
  while (i < text.size()) {
    if (text[i] == '#') {
      while (i < text.size() && text[i] != '\n') ++i;
      continue;
    }
    if (IsSeparator(text[i])) {
      ++i;
      continue;
    }
    size_t end = i;
    while (end < text.size() && !IsSeparator(text[end]) && text[end] != '#') ++end;
    double value = 0;
    const auto [stop, ec] = std::from_chars(text.data() + i, text.data() + end, value);
    if (ec != std::errc() || stop != text.data() + end || !std::isfinite(value)) {
      const std::string_view bad = text.substr(i, std::min<size_t>(end - i, 40));
      result.values.clear();
      result.error.append(1, '\'').append(bad).append("' is not a number");
      return result;
    }
    result.values.push_back(value);
    i = end;
  }
  if (result.values.size() != count) {
    result.error.append("expected ")
        .append(what)
        .append(" (" + std::to_string(count) + " numbers), found " +
                std::to_string(result.values.size()));
    result.values.clear();
  }
  return result;
}

MatrixTextResult LoadMatrixTextFile(const std::string& path, size_t count, std::string_view what) {
  MatrixTextResult result;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    result.error = path + ": cannot open for reading";
    return result;
  }
  // A small matrix is a few hundred bytes; anything past 64 KiB is not one.
  constexpr size_t kMaxBytes = 64 * 1024;
  std::string text(kMaxBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<size_t>(in.gcount()));
  if (in.bad()) {
    result.error = path + ": read error";
  } else if (text.size() > kMaxBytes) {
    result.error = path + ": larger than 64 KiB, not a small matrix";
  } else {
    result = ParseMatrixText(text, count, what);
    if (!result.ok()) result.error = path + ": " + result.error;
  }
  return result;
}

}  // namespace sightline::io
