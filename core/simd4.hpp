#pragma once
// Four-lane float and int vectors (GCC >= 12 / Clang vector extensions: SSE2 on x86-64, NEON on
// ARM), for the per-pixel and per-sample loops that the compiler does not vectorise by itself. Lane
// arithmetic is IEEE single precision, as the scalar code it replaces: results are bit-identical.
// Comparisons give Int4 lane masks, all ones (-1) where true; NaN compares false.
#include <cstring>

namespace sightline::core {

using Float4 = float __attribute__((vector_size(16)));
using Int4 = int __attribute__((vector_size(16)));

inline Float4 Load4(const float* p) {
  Float4 out;
  std::memcpy(&out, p, sizeof out);  // unaligned
  return out;
}

inline void Store4(float* p, Float4 v) { std::memcpy(p, &v, sizeof v); }

inline Float4 Splat4(float x) { return Float4{x, x, x, x}; }

// Lanes 0, 2, 4, 6 and 1, 3, 5, 7 of the 8 floats at p: the even and odd pixels of a row.
inline void LoadDeinterleaved(const float* p, Float4& even, Float4& odd) {
  const Float4 lo = Load4(p), hi = Load4(p + 4);
  even = __builtin_shufflevector(lo, hi, 0, 2, 4, 6);
  odd = __builtin_shufflevector(lo, hi, 1, 3, 5, 7);
}

// x, y and z of the 4 consecutive 3-float points at p (Eigen::Vector3f is 3 packed floats).
inline void LoadPoints4(const float* p, Float4& x, Float4& y, Float4& z) {
  const Float4 a = Load4(p), b = Load4(p + 4), c = Load4(p + 8);  // x0y0z0x1 y1z1x2y2 z2x3y3z3
  x = __builtin_shufflevector(__builtin_shufflevector(a, b, 0, 3, 6, 0), c, 0, 1, 2, 5);
  y = __builtin_shufflevector(__builtin_shufflevector(a, b, 1, 4, 7, 0), c, 0, 1, 2, 6);
  z = __builtin_shufflevector(__builtin_shufflevector(a, b, 2, 5, 0, 0), c, 0, 1, 4, 7);
}

inline Float4 Abs4(Float4 x) { return x < Float4{} ? -x : x; }
inline Float4 Max4(Float4 a, Float4 b) { return a < b ? b : a; }  // std::max's choice per lane

}  // namespace sightline::core
