#pragma once
// Process-wide malloc settings for programs that track frames (sightline track, the server, the
// benchmarks); call first thing in main(). Each frame allocates and frees buffers of 0.1-10 MB
// (range images, surfaces, pyramid levels) at the sensor's rate. With glibc's defaults the freed
// top of the heap goes back to the kernel and is faulted in again by the next frame, which costs
// more in a VM than the tracking itself: a 64x64 DP200 frame took 0.79 ms with the defaults and
// 0.49 ms with these on the 2-vCPU dev machine (docs/benchmarks.md). The price is that up to
// kKeepFreeBytes of freed memory stays mapped after a peak.
#ifdef __GLIBC__
#include <malloc.h>
#endif

namespace sightline::io {

inline constexpr int kFrameBufferMmapBytes = 32 << 20;  // larger blocks still get their own mmap
inline constexpr int kKeepFreeBytes = 256 << 20;

inline void KeepFrameBuffersMapped() {
#ifdef __GLIBC__
  // Both together: a fixed trim threshold alone also fixes the mmap threshold at its 128 KiB
  // default, and every frame buffer would then be a fresh mmap (measured: 3x slower 640x480).
  mallopt(M_MMAP_THRESHOLD, kFrameBufferMmapBytes);
  mallopt(M_TRIM_THRESHOLD, kKeepFreeBytes);
#endif
}

}  // namespace sightline::io
