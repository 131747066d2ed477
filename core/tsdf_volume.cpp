#include "core/tsdf_volume.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>
#include <future>
#include <limits>

#include "core/simd4.hpp"

namespace sightline::core {

namespace {
constexpr int kKeyBias = 1 << 20;  // block coordinates within +-2^20 blocks (+-126 km at 1.5 cm)
enum class SampleStatus { kOk, kUnobserved, kNoBlock };

// floor(x) for |x| < 2^31: std::floor is a library call on baseline x86-64 (no SSE4.1 round),
// and took most of a render's time.
inline int FloorToInt(float x) {
  const int truncated = static_cast<int>(x);
  return truncated - (x < static_cast<float>(truncated) ? 1 : 0);
}
}  // namespace

TsdfVolume::TsdfVolume(const TsdfConfig& config)
    : config_(config), inv_voxel_(static_cast<float>(1.0 / config.voxel_m)) {}

uint64_t TsdfVolume::Key(int bx, int by, int bz) {
  return (static_cast<uint64_t>(bx + kKeyBias) << 42) |
         (static_cast<uint64_t>(by + kKeyBias) << 21) | static_cast<uint64_t>(bz + kKeyBias);
}

const TsdfVolume::Block* TsdfVolume::Find(int bx, int by, int bz) const {
  const auto it = index_.find(Key(bx, by, bz));
  return it == index_.end() ? nullptr : &blocks_[it->second];
}

TsdfVolume::BlockVoxels TsdfVolume::FindBlock(int bx, int by, int bz) const {
  const Block* block = Find(bx, by, bz);
  return block ? BlockVoxels{block->tsdf, block->weight} : BlockVoxels{};
}

std::vector<TsdfVolume::BlockStamp> TsdfVolume::BlockStamps() const {
  std::vector<BlockStamp> out;
  out.reserve(coords_.size());
  for (size_t k = 0; k < coords_.size(); ++k)
    out.push_back({coords_[k].x, coords_[k].y, coords_[k].z, stamp_[k]});
  return out;
}

int TsdfVolume::FindOrAdd(int bx, int by, int bz) {
  const auto [it, added] = index_.try_emplace(Key(bx, by, bz), static_cast<int>(blocks_.size()));
  if (added) {
    blocks_.emplace_back();
    std::fill(std::begin(blocks_.back().tsdf), std::end(blocks_.back().tsdf), 1.0f);
    std::fill(std::begin(blocks_.back().weight), std::end(blocks_.back().weight), 0.0f);
    coords_.push_back({bx, by, bz});
    stamp_.push_back(0);
  }
  return it->second;
}

// Most of Integrate's time: built for AVX2 too, whose 8 lanes take a row of voxels at once.
// Defined before its first use: clang allows multiversioning only then.
SIGHTLINE_AVX2_CLONE void TsdfVolume::UpdateBlock(int index, const BlockCoord& coord,
                                                  const std::vector<float>& range_m,
                                                  const CameraModel& camera,
                                                  const Eigen::Isometry3d& T_sensor_world) {
  static_assert(kBlockSide == 8, "a row of voxels is one 8-lane vector");
  // One AVX2 register, or two SSE2 ones in the baseline build. Lane arithmetic is IEEE single
  // precision either way, so the map does not depend on the CPU.
  using Float8 = float __attribute__((vector_size(32)));
  using Int8 = int __attribute__((vector_size(32)));
  Block& block = blocks_[index];
  const double voxel = config_.voxel_m;
  const Eigen::Vector3d first_centre =
      (Eigen::Vector3d(coord.x, coord.y, coord.z) * kBlockSide + Eigen::Vector3d::Constant(0.5)) *
      voxel;
  const Eigen::Vector3f origin = (T_sensor_world * first_centre).cast<float>();
  const Eigen::Matrix3f step = (T_sensor_world.linear() * voxel).cast<float>();  // per voxel index
  // Float8{} + s: s in every lane.
  const Float8 fx = Float8{} + static_cast<float>(camera.fx);
  const Float8 fy = Float8{} + static_cast<float>(camera.fy);
  // + 0.5: truncation then rounds to the nearest pixel (negative coordinates are masked out).
  const Float8 cx = Float8{} + (static_cast<float>(camera.cx) + 0.5f);
  const Float8 cy = Float8{} + (static_cast<float>(camera.cy) + 0.5f);
  const float trunc = static_cast<float>(config_.truncation_m);
  const Float8 inv_trunc = Float8{} + 1.0f / trunc, one = Float8{} + 1.0f, zero = {};
  const Float8 max_weight = Float8{} + config_.max_weight, nan = Float8{} + kInvalidRange;
  const float max_range = static_cast<float>(config_.max_range_m);
  const bool radial = camera.range_kind == RangeKind::kRadial;
  const int w = camera.width, h = camera.height;
  const Float8 width = Float8{} + static_cast<float>(w), height = Float8{} + static_cast<float>(h);
  const Float8 lane_x = {0, 1, 2, 3, 4, 5, 6, 7};
  const Float8 step_x = step(0, 0) * lane_x, step_y = step(1, 0) * lane_x,
               step_z = step(2, 0) * lane_x;
  const float* range = range_m.data();
  for (int z = 0; z < kBlockSide; ++z)
    for (int y = 0; y < kBlockSide; ++y) {
      const Eigen::Vector3f row =
          origin + step.col(2) * static_cast<float>(z) + step.col(1) * static_cast<float>(y);
      const Float8 px = row.x() + step_x, py = row.y() + step_y, pz = row.z() + step_z;
      const Float8 inv_z = one / pz;
      // The nearest pixel: the projective distance is taken along its ray.
      const Float8 uf = fx * px * inv_z + cx, vf = fy * py * inv_z + cy;
      const Int8 inside = (pz > 1e-3f) & (uf >= zero) & (vf >= zero) & (uf < width) & (vf < height);
      // Lanes outside the image read pixel 0 and are then masked out: no branch per lane.
      const Int8 pixel = (__builtin_convertvector(vf, Int8) & inside) * w +
                         (__builtin_convertvector(uf, Int8) & inside);
      const Float8 gathered = {range[pixel[0]], range[pixel[1]], range[pixel[2]], range[pixel[3]],
                               range[pixel[4]], range[pixel[5]], range[pixel[6]], range[pixel[7]]};
      const Float8 measured = (inside & (gathered <= max_range)) ? gathered : nan;
      Float8 voxel_range = pz;
      if (radial) {
        const Float8 squared = px * px + py * py + pz * pz;
        const Float4 lo = Sqrt4(__builtin_shufflevector(squared, squared, 0, 1, 2, 3));
        const Float4 hi = Sqrt4(__builtin_shufflevector(squared, squared, 4, 5, 6, 7));
        voxel_range = __builtin_shufflevector(lo, hi, 0, 1, 2, 3, 4, 5, 6, 7);
      }
      const Float8 d = measured - voxel_range;
      // Hidden behind the surface (d < -trunc) says nothing about a voxel; NaN: no measurement.
      const Int8 update = d >= -trunc;
      Int8 any = update;
      any |= __builtin_shufflevector(any, any, 4, 5, 6, 7, 0, 1, 2, 3);
      any |= __builtin_shufflevector(any, any, 2, 3, 0, 1, 6, 7, 4, 5);
      any |= __builtin_shufflevector(any, any, 1, 0, 3, 2, 5, 4, 7, 6);
      if (!any[0]) continue;
      float* tsdf_row = block.tsdf + (z * kBlockSide + y) * kBlockSide;
      float* weight_row = block.weight + (z * kBlockSide + y) * kBlockSide;
      Float8 weight, tsdf;
      std::memcpy(&weight, weight_row, sizeof weight);
      std::memcpy(&tsdf, tsdf_row, sizeof tsdf);
      const Float8 f = d * inv_trunc;
      const Float8 fused = (tsdf * weight + (f < one ? f : one)) / (weight + one);
      const Float8 grown = weight + one;
      const Float8 new_tsdf = update ? fused : tsdf;
      const Float8 new_weight = update ? (grown < max_weight ? grown : max_weight) : weight;
      std::memcpy(tsdf_row, &new_tsdf, sizeof new_tsdf);
      std::memcpy(weight_row, &new_weight, sizeof new_weight);
    }
}

void TsdfVolume::Integrate(const std::vector<float>& range_m, const CameraModel& camera,
                           const Eigen::Isometry3d& T_world_sensor) {
  ++integrations_;
  const double block_m = config_.voxel_m * kBlockSide;
  const double trunc = config_.truncation_m;
  // Ranges beyond max_range_m are not used (nor NaN, which compares false).
  const float max_range = static_cast<float>(config_.max_range_m);
  float farthest = 0;
  for (const float r : range_m)
    if (r > farthest && r <= max_range) farthest = r;
  if (!(farthest > 0)) return;  // nothing measured
  int stride = config_.allocation_stride_px;
  if (stride <= 0) {
    const double spacing_px = 0.5 * block_m * std::min(camera.fx, camera.fy) / farthest;
    stride = static_cast<int>(std::clamp(spacing_px, 1.0, static_cast<double>(kBlockSide)));
  }
  // Blocks within the truncation band of the sampled pixels, each listed once. Neighbouring
  // samples mostly fall in the block the previous one did: that needs no hash lookup.
  std::vector<int> touched;
  const double step_m = 0.5 * block_m;
  const int steps = static_cast<int>(std::ceil(2 * trunc / step_m)) + 1;
  // The block of the previous pixel's sample at the same step along its ray.
  std::vector<Eigen::Vector3d> last_block(
      steps, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  auto touch = [&](const Eigen::Vector3d& x, int step) {
    const Eigen::Vector3d b = (x / block_m).array().floor();
    if (b == last_block[step]) return;
    last_block[step] = b;
    if (!b.allFinite() || !(b.cwiseAbs().maxCoeff() < kKeyBias))
      return;  // not finite, or beyond the key's range
    const int index =
        FindOrAdd(static_cast<int>(b.x()), static_cast<int>(b.y()), static_cast<int>(b.z()));
    if (stamp_[index] == integrations_) return;
    stamp_[index] = integrations_;
    touched.push_back(index);
  };
  const Eigen::Vector3d origin = T_world_sensor.translation();
  for (int v = 0; v < camera.height; v += stride)
    for (int u = 0; u < camera.width; u += stride) {
      const float r = range_m[static_cast<size_t>(v) * camera.width + u];
      if (!(r > 0 && r <= max_range)) continue;  // NaN: invalid
      const Eigen::Vector3d ray = T_world_sensor.linear() * camera.Backproject(u, v, 1.0);
      for (int step = 0; step < steps; ++step)
        touch(origin + ray * std::min(r - trunc + step * step_m, r + trunc), step);
    }
  const Eigen::Isometry3d T_sensor_world = T_world_sensor.inverse();
  for (const int index : touched)
    UpdateBlock(index, coords_[index], range_m, camera, T_sensor_world);
  if (blocks_.size() > config_.max_blocks) Evict();
}

TsdfState TsdfVolume::State() const {
  TsdfState state;
  state.integrations = integrations_;
  state.stamps = stamp_;
  state.block_coords.reserve(3 * coords_.size());
  for (const BlockCoord& c : coords_)
    state.block_coords.insert(state.block_coords.end(), {c.x, c.y, c.z});
  state.tsdf.reserve(blocks_.size() * kBlockVoxels);
  state.weight.reserve(blocks_.size() * kBlockVoxels);
  for (const Block& b : blocks_) {
    state.tsdf.insert(state.tsdf.end(), std::begin(b.tsdf), std::end(b.tsdf));
    state.weight.insert(state.weight.end(), std::begin(b.weight), std::end(b.weight));
  }
  return state;
}

bool TsdfVolume::SetState(const TsdfState& state) {
  const size_t n = state.stamps.size();
  if (state.block_coords.size() != 3 * n || state.tsdf.size() != n * kBlockVoxels ||
      state.weight.size() != n * kBlockVoxels || n > config_.max_blocks)
    return false;
  for (const uint32_t stamp : state.stamps)
    if (stamp > state.integrations) return false;
  for (const int32_t c : state.block_coords)
    if (c <= -kKeyBias || c >= kKeyBias) return false;
  for (const float d : state.tsdf)
    if (!(d >= -1.0f && d <= 1.0f)) return false;
  for (const float w : state.weight)
    if (!(w >= 0.0f) || !std::isfinite(w)) return false;
  std::unordered_map<uint64_t, int> index;
  index.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    const int32_t* c = &state.block_coords[3 * k];
    if (!index.emplace(Key(c[0], c[1], c[2]), static_cast<int>(k)).second) return false;
  }
  index_ = std::move(index);
  blocks_.resize(n);
  coords_.resize(n);
  for (size_t k = 0; k < n; ++k) {
    std::copy_n(&state.tsdf[k * kBlockVoxels], kBlockVoxels, blocks_[k].tsdf);
    std::copy_n(&state.weight[k * kBlockVoxels], kBlockVoxels, blocks_[k].weight);
    coords_[k] = {state.block_coords[3 * k], state.block_coords[3 * k + 1],
                  state.block_coords[3 * k + 2]};
  }
  stamp_ = state.stamps;
  integrations_ = state.integrations;
  return true;
}

void TsdfVolume::Evict() {
  // Keep the newest 7/8 of the budget (so that eviction runs once per 1/8 of growth, not every
  // frame): those with the latest stamps; ties at the threshold stamp go by block order.
  const size_t keep = std::max<size_t>(config_.max_blocks - config_.max_blocks / 8, 1);
  std::vector<uint32_t> stamps = stamp_;
  std::nth_element(stamps.begin(), stamps.begin() + static_cast<ptrdiff_t>(stamps.size() - keep),
                   stamps.end());
  const uint32_t threshold = stamps[stamps.size() - keep];
  size_t newer = 0;  // blocks strictly newer than the threshold are all kept
  for (const uint32_t s : stamp_) newer += s > threshold ? 1 : 0;
  size_t ties_kept = keep - newer;
  size_t out = 0;
  index_.clear();
  for (size_t k = 0; k < blocks_.size(); ++k) {
    const bool kept = stamp_[k] > threshold || (stamp_[k] == threshold && ties_kept > 0);
    if (!kept) continue;
    if (stamp_[k] == threshold) --ties_kept;
    if (out != k) {
      blocks_[out] = blocks_[k];
      coords_[out] = coords_[k];
      stamp_[out] = stamp_[k];
    }
    index_.emplace(Key(coords_[out].x, coords_[out].y, coords_[out].z), static_cast<int>(out));
    ++out;
  }
  blocks_.resize(out);
  coords_.resize(out);
  stamp_.resize(out);
}

std::vector<float> TsdfVolume::Render(const CameraModel& camera,
                                      const Eigen::Isometry3d& T_world_sensor,
                                      const std::vector<float>& hint_range_m, int threads) const {
  const int w = camera.width, h = camera.height;
  std::vector<float> out(static_cast<size_t>(w) * h, kInvalidRange);
  if (!T_world_sensor.matrix().allFinite()) return out;  // no pose, nothing seen
  const float max_range = static_cast<float>(config_.max_range_m);
  const float block_m = static_cast<float>(config_.voxel_m) * kBlockSide;
  if (!(T_world_sensor.translation().cwiseAbs().maxCoeff() < (kKeyBias - 1) * block_m))
    return out;  // beyond every block the map can hold
  const bool hinted = hint_range_m.size() == out.size();
  auto is_hint = [&](float r) { return r > 0 && r <= max_range; };  // NaN compares false
  // A ray without a hint searches the range the hints span (min_range_m to max_range_m when there
  // are none): the empty space beyond took 13 % of a 320x240 render (BM_TsdfRender).
  float nearest_hint = max_range, farthest_hint = 0;
  if (hinted)
    for (const float r : hint_range_m)
      if (is_hint(r)) {
        nearest_hint = std::min(nearest_hint, r);
        farthest_hint = std::max(farthest_hint, r);
      }
  if (!(farthest_hint > 0)) {
    nearest_hint = static_cast<float>(config_.min_range_m);
    farthest_hint = static_cast<float>(config_.max_range_m);
  }
  const Eigen::Matrix3f R = T_world_sensor.linear().cast<float>();
  const Eigen::Vector3f t = T_world_sensor.translation().cast<float>();
  const float voxel = static_cast<float>(config_.voxel_m);
  const float trunc = static_cast<float>(config_.truncation_m);
  const float half_block = 0.5f * voxel * kBlockSide;

  // Rows [v_begin, v_end); each ray is independent of the others, so any split of the rows
  // gives the same image.
  auto render_rows = [&](int v_begin, int v_end) {
    // One block lookup per block a ray passes through, not per voxel read.
    struct CachedBlock {
      int x = INT_MIN, y = INT_MIN, z = INT_MIN;
      const Block* block = nullptr;
    } cache;
    auto block_of = [&](int bx, int by, int bz) {
      if (bx != cache.x || by != cache.y || bz != cache.z) cache = {bx, by, bz, Find(bx, by, bz)};
      return cache.block;
    };
    auto voxel_at = [&](int ix, int iy, int iz, float& f) {
      const Block* block = block_of(ix >> 3, iy >> 3, iz >> 3);  // >> floors negatives too
      if (!block) return SampleStatus::kNoBlock;
      const int k = ((iz & 7) * kBlockSide + (iy & 7)) * kBlockSide + (ix & 7);
      if (!(block->weight[k] > 0)) return SampleStatus::kUnobserved;
      f = block->tsdf[k];
      return SampleStatus::kOk;
    };
    // Trilinear interpolation between the 8 voxel centres around x, over those observed: a voxel
    // whose nearest pixel was a hole in every frame so far has no value, and scattered holes (22 %
    // of a noisy 640x480 frame halved to 320x240) left most samples unusable when all 8 had to be
    // observed. At least half of the interpolation weight must be observed.
    auto sample = [&](const Eigen::Vector3f& x, float& tsdf) {
      const Eigen::Vector3f g = x * inv_voxel_ - Eigen::Vector3f::Constant(0.5f);
      const int ix = FloorToInt(g.x()), iy = FloorToInt(g.y()), iz = FloorToInt(g.z());
      const float fx = g.x() - ix, fy = g.y() - iy, fz = g.z() - iz;
      float c[8];
      unsigned observed = 0;
      if ((ix & 7) != 7 && (iy & 7) != 7 && (iz & 7) != 7) {
        // All 8 in one block (2 of 3 samples): one lookup, not one per corner, which the
        // one-block cache lost to a neighbour's block at every border.
        const Block* block = block_of(ix >> 3, iy >> 3, iz >> 3);
        if (!block) return SampleStatus::kNoBlock;  // the caller may step a block
        const int k0 = ((iz & 7) * kBlockSide + (iy & 7)) * kBlockSide + (ix & 7);
        for (int n = 0; n < 8; ++n) {
          const int k =
              k0 + (n & 1) + ((n >> 1) & 1) * kBlockSide + (n >> 2) * kBlockSide * kBlockSide;
          if (!(block->weight[k] > 0)) continue;
          c[n] = block->tsdf[k];
          observed |= 1u << n;
        }
      } else {
        for (int n = 0; n < 8; ++n) {
          const SampleStatus s = voxel_at(ix + (n & 1), iy + ((n >> 1) & 1), iz + (n >> 2), c[n]);
          if (s == SampleStatus::kNoBlock && n == 0) return s;  // the caller may step a block
          if (s == SampleStatus::kOk) observed |= 1u << n;
        }
      }
      if (observed == 0xFF) {
        const float c00 = c[0] + fx * (c[1] - c[0]), c10 = c[2] + fx * (c[3] - c[2]);
        const float c01 = c[4] + fx * (c[5] - c[4]), c11 = c[6] + fx * (c[7] - c[6]);
        const float c0 = c00 + fy * (c10 - c00), c1 = c01 + fy * (c11 - c01);
        tsdf = c0 + fz * (c1 - c0);
        return SampleStatus::kOk;
      }
      float sum = 0, weight = 0;
      for (int n = 0; n < 8; ++n) {
        if (!(observed & (1u << n))) continue;
        const float w = ((n & 1) ? fx : 1 - fx) * ((n & 2) ? fy : 1 - fy) * ((n & 4) ? fz : 1 - fz);
        sum += w * c[n];
        weight += w;
      }
      if (!(weight >= 0.5f)) return SampleStatus::kUnobserved;
      tsdf = sum / weight;
      return SampleStatus::kOk;
    };

    for (int v = v_begin; v < v_end; ++v)
      for (int u = 0; u < w; ++u) {
        const size_t k = static_cast<size_t>(v) * w + u;
        const Eigen::Vector3d ray =
            camera.range_kind == RangeKind::kRadial ? camera.UnitRay(u, v) : camera.RayZ1(u, v);
        const Eigen::Vector3f direction = R * ray.cast<float>();
        const bool has_hint = hinted && is_hint(hint_range_m[k]);
        float s = std::max(static_cast<float>(config_.min_range_m),
                           (has_hint ? hint_range_m[k] : nearest_hint) - trunc);
        const float end = (has_hint ? hint_range_m[k] : farthest_hint) + trunc;
        bool have_front = false;  // the previous sample was observed and in front of a surface
        float s_front = 0, f_front = 0;
        while (s <= end) {
          float f = 0;
          const SampleStatus status = sample(t + direction * s, f);
          if (status != SampleStatus::kOk) {
            have_front = false;
            s += status == SampleStatus::kNoBlock && !has_hint ? half_block : voxel;
            continue;
          }
          if (f <= 0) {
            // The first crossing from in front to behind is the surface; a ray that starts behind
            // one (f <= 0 at once) found none it can trust.
            if (have_front) out[k] = s_front + (s - s_front) * f_front / (f_front - f);
            break;
          }
          have_front = true;
          s_front = s;
          f_front = f;
          // f * truncation is about the distance to the surface: step most of it.
          s += std::max(0.5f * voxel, 0.8f * f * trunc);
        }
      }
  };
  if (threads > 1 && h > 1) {
    // The lower half on another core (Tracker::FuseInBackground's second thread is idle then:
    // a render waits for the fusions first). Find() only reads the block index.
    std::future<void> lower = std::async(std::launch::async, render_rows, h / 2, h);
    render_rows(0, h / 2);
    lower.get();
  } else {
    render_rows(0, h);
  }
  return out;
}

}  // namespace sightline::core
