#pragma once
// Four-lane float and int vectors (GCC >= 12 / Clang vector extensions: SSE2 on x86-64, NEON on
// ARM), for the per-pixel and per-sample loops that the compiler does not vectorise by itself. Lane
// arithmetic is IEEE single precision, as the scalar code it replaces: results are bit-identical.
// Comparisons give Int4 lane masks, all ones (-1) where true; NaN compares false.
#include <cmath>
#include <cstring>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

// Marks a function to be built twice, for AVX2 and for baseline x86-64, chosen at load time: the
// same vector arithmetic with AVX2's encoding (and 8-lane vectors in one register). Not FMA:
// contracted products round differently from the scalar code, and results must not depend on the
// CPU. Not under ThreadSanitizer: the clone's resolver runs while the program is being loaded,
// before the TSan runtime is, and its instrumented entry crashed there.
#if defined(__x86_64__) && !defined(__SANITIZE_THREAD__)
#define SIGHTLINE_AVX2_CLONE __attribute__((target_clones("avx2", "default")))
#else
#define SIGHTLINE_AVX2_CLONE
#endif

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

// Correctly rounded square root per lane (as std::sqrt; one instruction on SSE).
inline Float4 Sqrt4(Float4 x) {
#if defined(__SSE__)
  return _mm_sqrt_ps(x);
#else
  return Float4{std::sqrt(x[0]), std::sqrt(x[1]), std::sqrt(x[2]), std::sqrt(x[3])};
#endif
}

}  // namespace sightline::core
