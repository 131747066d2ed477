#pragma once
// A truncated signed distance map of everything tracked so far (Curless & Levoy 1996, as in
// KinectFusion): the world is cut into 8x8x8-voxel blocks, allocated only where a surface was
// seen; each voxel holds the weighted mean of the projective distance d = r_measured - r_voxel,
// truncated to +-truncation_m and divided by it, and the weight of its observations.
//
// Frame-to-model tracking aligns a new frame to this map rendered at the reference pose instead
// of to one earlier frame: the rendered surface averages every frame that saw it (less noise
// than any one of them) and places it where the map has it (so error accumulates more slowly
// than one link per keyframe).
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "core/camera_model.hpp"
#include "core/range_image.hpp"

namespace sightline::core {

struct TsdfConfig {
  double voxel_m = 0.015;
  double truncation_m = 0.06;  // larger than the range noise, or one frame carves another's surface
  float max_weight = 64;       // the mean forgets older frames beyond this many observations
  // Pixels sampled when allocating blocks (every n-th in each direction); 0 = as sparse as lets
  // neighbouring samples at the frame's farthest range lie within half a block (8 voxels) of
  // each other, so that every block a surface passes through is still reached.
  int allocation_stride_px = 0;
  double min_range_m = 0.2;   // no ray starts nearer; a render without any hint marches from
  double max_range_m = 20.0;  // min_range_m to here; ranges beyond are neither fused nor hints
  // Memory bound: beyond this many blocks (4 KiB each: 16384 = 64 MiB, ~115 m^2 of surface at
  // 1.5 cm voxels) the blocks fused longest ago are dropped, down to 7/8 of it. Tracking needs
  // the map around the sensor; what was left behind long ago is rebuilt when seen again.
  size_t max_blocks = 16384;
};

// A map's exact contents (TsdfVolume::State), e.g. for a snapshot a restarted tracker continues
// from without fusing every frame again. Per block, in the map's own order: its block
// coordinates (x, y, z), the last integration that touched it, and its voxels' distances and
// weights (TsdfVolume::kVoxelsPerBlock each, x fastest).
struct TsdfState {
  std::vector<int32_t> block_coords;  // 3 per block
  std::vector<uint32_t> stamps;       // 1 per block
  std::vector<float> tsdf;            // kVoxelsPerBlock per block, in [-1, 1]
  std::vector<float> weight;          // kVoxelsPerBlock per block, >= 0
  uint32_t integrations = 0;          // Integrate() calls so far
};

class TsdfVolume {
 public:
  static constexpr int kVoxelsPerBlock = 512;

  explicit TsdfVolume(const TsdfConfig& config);

  // Fuses `range_m` (camera.width x camera.height, in the camera's range kind, NaN = invalid),
  // seen from T_world_sensor.
  void Integrate(const std::vector<float>& range_m, const CameraModel& camera,
                 const Eigen::Isometry3d& T_world_sensor);

  // The map's surface as a range image seen from T_world_sensor (NaN where no surface is found).
  // `hint_range_m` (same size, or empty): where each ray should find the surface, e.g. the frame
  // just fused from this pose; a ray then searches only within 2 truncation distances of it,
  // and a ray without a hint searches the range the hints span (min_range_m to max_range_m when
  // there are no hints).
  // `threads` 2: half the rows on another thread (the same image).
  std::vector<float> Render(const CameraModel& camera, const Eigen::Isometry3d& T_world_sensor,
                            const std::vector<float>& hint_range_m, int threads = 1) const;

  // The contents, and a map set to them: SetState(State()) changes nothing, so Integrate and
  // Render then give what they would have. SetState refuses (false, the map unchanged) a state
  // that no map could have: sizes that disagree, a block twice or out of range, values outside
  // [-1, 1] or a negative weight, more blocks than config().max_blocks, or stamps past the
  // integration count.
  TsdfState State() const;
  bool SetState(const TsdfState& state);

  // Read access for surface extraction. A block's voxels, x fastest (voxel (i, j, k) of block
  // (bx, by, bz) is centred at ((8 bx + i + 0.5) voxel_m, ...)); null pointers where no block.
  struct BlockVoxels {
    const float* tsdf = nullptr;
    const float* weight = nullptr;
  };
  BlockVoxels FindBlock(int bx, int by, int bz) const;
  // Every block's coordinates and the last Integrate() that touched it (its stamp).
  struct BlockStamp {
    int x, y, z;
    uint32_t stamp;
  };
  std::vector<BlockStamp> BlockStamps() const;

  size_t block_count() const { return blocks_.size(); }
  size_t memory_bytes() const { return blocks_.size() * sizeof(Block); }
  const TsdfConfig& config() const { return config_; }

 private:
  static constexpr int kBlockSide = 8;
  static constexpr int kBlockVoxels = kBlockSide * kBlockSide * kBlockSide;
  static_assert(kBlockVoxels == kVoxelsPerBlock);
  struct Block {
    float tsdf[kBlockVoxels];    // d / truncation_m, in [-1, 1]
    float weight[kBlockVoxels];  // 0 = never observed
  };
  struct BlockCoord {
    int x, y, z;
  };
  static uint64_t Key(int bx, int by, int bz);
  const Block* Find(int bx, int by, int bz) const;
  int FindOrAdd(int bx, int by, int bz);  // index into blocks_
  // Drops the blocks touched longest ago when there are more than config_.max_blocks.
  void Evict();
  void UpdateBlock(int index, const BlockCoord& coord, const std::vector<float>& range_m,
                   const CameraModel& camera, const Eigen::Isometry3d& T_sensor_world);

  TsdfConfig config_;
  float inv_voxel_;
  std::unordered_map<uint64_t, int> index_;
  std::vector<Block> blocks_;
  std::vector<BlockCoord> coords_;  // of blocks_[k]
  std::vector<uint32_t> stamp_;     // of blocks_[k]: the last Integrate() that touched it
  uint32_t integrations_ = 0;
};

}  // namespace sightline::core
