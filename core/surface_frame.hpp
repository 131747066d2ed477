#pragma once
// A range image prepared for registration and meshing: sensor-frame vertices, normals, the noise
// sigma of every pixel, and which triangles of the pixel grid are surface.
//
// Triangulation of the grid (paper §3.1): the quad with top-left pixel (i, j) is split along its
// diagonal (i, j)-(i+1, j+1) into triangle A = {(i,j), (i+1,j), (i+1,j+1)} (covering
// frac(u) >= frac(v)) and triangle B = {(i,j), (i+1,j+1), (i,j+1)}. A triangle is surface when
// its three pixels are valid and pairwise continuous (ContinuityTest).
#include <cstdint>
#include <vector>

#include "core/camera_model.hpp"
#include "core/noise_model.hpp"
#include "core/range_image.hpp"
#include "core/surface_continuity.hpp"

namespace sightline::core {

inline constexpr uint8_t kTriangleA = 1;
inline constexpr uint8_t kTriangleB = 2;

// The plane of a grid triangle with vertices a, b, c: m = (b - a) x (c - a), unnormalised, and
// d = m . a, so the ray x meets it at x (d / m . x). All zero for a triangle that is not surface
// (a ray then never meets it). The ICP reads one of these per pair instead of three vertices.
struct TrianglePlane {
  float m[3];
  float d;
};

struct SurfaceFrame {
  CameraModel camera;
  std::vector<float> range_m;            // the (bias-corrected) range image; NaN = invalid
  std::vector<Eigen::Vector3f> points;   // sensor frame, m; NaN where invalid
  std::vector<Eigen::Vector3f> normals;  // unit, facing the sensor; NaN where not estimable
  std::vector<float> sigma_m;            // range noise sigma per pixel from the noise model
  std::vector<uint8_t> triangles;        // (width-1)*(height-1) quads, kTriangleA | kTriangleB bits
  // 2 per quad, triangle A at 2 * quad and B at 2 * quad + 1; empty until TrianglePlanes() fills
  // it for a frame that registrations use as their scene (AlignLineOfSight builds its own
  // otherwise). Not built by PrepareSurface: with keyframes most frames are only ever a model,
  // and a 320x240 frame's planes (2.4 MB) cost more to write than its registrations would save.
  std::vector<TrianglePlane> planes;
  // Which normal the ICP compares a match against: the hit triangle's own (exact for planar
  // pieces) or the nearest pixel's estimated one. A triangle spans one pixel pitch, so when the
  // range noise approaches the pitch its normal is mostly noise (SurfaceConfig below).
  bool match_pixel_normals = false;
  // Normals were estimated only at pixels whose u and v are multiples of this (PrepareSurface's
  // normal_stride); CompleteNormals() fills in the rest when the frame becomes a scene.
  int normal_stride = 1;
  // The tangent baseline, in pixels, its normals were estimated with (NormalRadiusPx). A frame
  // prepared to be aligned may have a narrower one than a scene's; CompleteNormals then redoes
  // them all when it becomes a scene.
  int normal_radius_px = 0;

  int width() const { return camera.width; }
  int height() const { return camera.height; }
  int QuadIndex(int i, int j) const { return j * (camera.width - 1) + i; }
  int ValidNormalCount() const;
};

struct SurfaceConfig {
  ContinuityConfig continuity;
  // Tangent baseline for normals (see EstimateNormals); 0 = scale with the image: 2 px at 64 px
  // wide, width/32 above, so the baseline spans the same field of view at any resolution.
  int normal_radius_px = 0;
  // Compare matches against pixel normals when the median range sigma exceeds this fraction of
  // the median pixel pitch (range / focal length): 64x64 DP200 frames have ~0.25, 640x480 ~2.5.
  double max_sigma_per_pitch_for_triangle_normals = 0.5;
};

// The plane of triangle A or B of `quad` (zero when it is not surface), and all of them.
TrianglePlane TrianglePlaneOf(const SurfaceFrame& frame, int quad, bool triangle_a);
std::vector<TrianglePlane> TrianglePlanes(const SurfaceFrame& frame);

// The normal radius PrepareSurface uses for an image `width_px` wide.
int NormalRadiusPx(const SurfaceConfig& config, int width_px);

// Precondition: image.width/height equal camera's. Pixels with no intensity use sigma(range).
// normal_stride > 1: normals only where a registration samples the frame as its model, every
// normal_stride-th pixel in u and v (EstimateNormals).
SurfaceFrame PrepareSurface(const RangeImage& image, const CameraModel& camera,
                            const NoiseModel& noise, const SurfaceConfig& config = {},
                            int normal_stride = 1);

// Estimates the normals PrepareSurface skipped (normal_stride > 1) with `config`'s baseline, and
// all of them again when they were estimated with another one; a scene's ray hits need them at
// every pixel. Does nothing when they are all there, at that baseline.
void CompleteNormals(SurfaceFrame& frame, const SurfaceConfig& config = {});

}  // namespace sightline::core
