#include "server/motion_state_codec.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>

namespace sightline::server {
namespace {

// core::TrackerMotionState as stored in sessions.tracker_state (host little-endian, like the
// frame payloads): int64 frames, three 4x4 column-major double matrices, the flags
// has_reference and reference_is_last (a byte each), then int64 last_interval_ns and the byte
// last_tracked, then int64 rebuilt_at, int64 rebuilt_reference_index, the bytes
// rebuilt_reference_is_last and rebuilt_last_tracked, and the matrices T_world_rebuilt_reference
// and T_world_rebuilt_last, then the doubles last_inlier_ratio and typical_residual_scale. Older
// states end after the first two flags (V1), after last_tracked (V2), after T_world_rebuilt_last
// (V3) or after last_inlier_ratio (V4); what they lack keeps its default (never rebuilt; the
// inlier ratio and the typical residual unknown).
constexpr size_t kMotionStateV1Bytes = sizeof(int64_t) + 3 * 16 * sizeof(double) + 2;
constexpr size_t kMotionStateV2Bytes = kMotionStateV1Bytes + sizeof(int64_t) + 1;
constexpr size_t kMotionStateV3Bytes =
    kMotionStateV2Bytes + 2 * sizeof(int64_t) + 2 + 2 * 16 * sizeof(double);
constexpr size_t kMotionStateV4Bytes = kMotionStateV3Bytes + sizeof(double);
constexpr size_t kMotionStateBytes = kMotionStateV4Bytes + sizeof(double);

}  // namespace

std::string SaveMotionState(const core::TrackerMotionState& s) {
  std::string out(kMotionStateBytes, '\0');
  char* p = out.data();
  const int64_t frames = s.frames;
  std::memcpy(p, &frames, sizeof frames);
  p += sizeof frames;
  for (const Eigen::Isometry3d* T : {&s.T_world_reference, &s.T_world_last, &s.T_last_motion}) {
    std::memcpy(p, T->matrix().data(), 16 * sizeof(double));
    p += 16 * sizeof(double);
  }
  *p++ = s.has_reference ? 1 : 0;
  *p++ = s.reference_is_last ? 1 : 0;
  std::memcpy(p, &s.last_interval_ns, sizeof s.last_interval_ns);
  p += sizeof s.last_interval_ns;
  *p++ = s.last_tracked ? 1 : 0;
  for (const int64_t v : {int64_t{s.rebuilt_at}, int64_t{s.rebuilt_reference_index}}) {
    std::memcpy(p, &v, sizeof v);
    p += sizeof v;
  }
  *p++ = s.rebuilt_reference_is_last ? 1 : 0;
  *p++ = s.rebuilt_last_tracked ? 1 : 0;
  for (const Eigen::Isometry3d* T : {&s.T_world_rebuilt_reference, &s.T_world_rebuilt_last}) {
    std::memcpy(p, T->matrix().data(), 16 * sizeof(double));
    p += 16 * sizeof(double);
  }
  std::memcpy(p, &s.last_inlier_ratio, sizeof s.last_inlier_ratio);
  p += sizeof s.last_inlier_ratio;
  std::memcpy(p, &s.typical_residual_scale, sizeof s.typical_residual_scale);
  return out;
}

bool LoadMotionState(const std::string& in, core::TrackerMotionState* s) {
  if (in.size() != kMotionStateV1Bytes && in.size() != kMotionStateV2Bytes &&
      in.size() != kMotionStateV3Bytes && in.size() != kMotionStateV4Bytes &&
      in.size() != kMotionStateBytes)
    return false;
  const char* p = in.data();
  int64_t frames = 0;
  std::memcpy(&frames, p, sizeof frames);
  p += sizeof frames;
  s->frames = static_cast<int>(frames);
  for (Eigen::Isometry3d* T : {&s->T_world_reference, &s->T_world_last, &s->T_last_motion}) {
    std::memcpy(T->matrix().data(), p, 16 * sizeof(double));
    p += 16 * sizeof(double);
  }
  s->has_reference = *p++ != 0;
  s->reference_is_last = *p++ != 0;
  if (in.size() >= kMotionStateV2Bytes) {
    std::memcpy(&s->last_interval_ns, p, sizeof s->last_interval_ns);
    p += sizeof s->last_interval_ns;
    s->last_tracked = *p++ != 0;
  }
  if (in.size() >= kMotionStateV3Bytes) {
    int64_t rebuilt_at = 0, rebuilt_reference_index = -1;
    std::memcpy(&rebuilt_at, p, sizeof rebuilt_at);
    p += sizeof rebuilt_at;
    std::memcpy(&rebuilt_reference_index, p, sizeof rebuilt_reference_index);
    p += sizeof rebuilt_reference_index;
    // Out of int's range is no state this server wrote: refuse it, as a wrong size.
    if (rebuilt_at < 0 || rebuilt_at > s->frames || rebuilt_reference_index < -1 ||
        rebuilt_reference_index >= rebuilt_at)
      return false;
    s->rebuilt_at = static_cast<int>(rebuilt_at);
    s->rebuilt_reference_index = static_cast<int>(rebuilt_reference_index);
    s->rebuilt_reference_is_last = *p++ != 0;
    s->rebuilt_last_tracked = *p++ != 0;
    for (Eigen::Isometry3d* T : {&s->T_world_rebuilt_reference, &s->T_world_rebuilt_last}) {
      std::memcpy(T->matrix().data(), p, 16 * sizeof(double));
      p += 16 * sizeof(double);
    }
  }
  if (in.size() >= kMotionStateV4Bytes) {
    double ratio = 0;
    std::memcpy(&ratio, p, sizeof ratio);
    p += sizeof ratio;
    if (!(ratio >= 0 && ratio <= 1)) return false;  // also NaN: no share this server wrote
    s->last_inlier_ratio = ratio;
  }
  if (in.size() >= kMotionStateBytes) {
    double scale = 0;
    std::memcpy(&scale, p, sizeof scale);
    if (!(scale >= 0 && std::isfinite(scale))) return false;  // no scale this server wrote
    s->typical_residual_scale = scale;
  }
  return true;
}

}  // namespace sightline::server
