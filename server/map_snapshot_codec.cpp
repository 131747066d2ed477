#include "server/map_snapshot_codec.hpp"

#include <zstd.h>

#include <cstdint>
#include <cstring>

#include "proto/wire/crc32c.hpp"

namespace sightline::server {
namespace {

constexpr char kMagic[4] = {'S', 'L', 'M', 'S'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 4 + 4 + 8 + 4;
// Far above any map the tracker keeps (TsdfConfig::max_blocks: 16384 blocks, 64 MiB) and any
// image (4096 px a side), so a damaged size cannot make the decoder allocate without bound.
constexpr uint64_t kMaxPayloadBytes = uint64_t{1} << 30;
constexpr uint64_t kMaxBlocks = uint64_t{1} << 18;
constexpr uint32_t kMaxKeyframes = 64;
constexpr int32_t kMaxSide = 4096;

class Writer {
 public:
  template <typename T>
  void Put(const T& value) {
    Bytes(&value, sizeof value);
  }
  template <typename T>
  void PutArray(const std::vector<T>& values) {
    Bytes(values.data(), values.size() * sizeof(T));
  }
  void Bytes(const void* data, size_t size) {
    if (size > 0) out_.append(static_cast<const char*>(data), size);  // data() may be null if 0
  }
  std::string& out() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  explicit Reader(const std::string& in) : in_(in) {}
  template <typename T>
  bool Get(T* value) {
    return Bytes(value, sizeof *value);
  }
  template <typename T>
  bool GetArray(uint64_t count, std::vector<T>* values) {
    if (count > (in_.size() - pos_) / sizeof(T)) return false;
    values->resize(count);
    return Bytes(values->data(), count * sizeof(T));
  }
  bool Bytes(void* data, size_t size) {
    if (size > in_.size() - pos_) return false;
    if (size == 0) return true;  // an empty vector's data() may be null, which memcpy must not get
    std::memcpy(data, in_.data() + pos_, size);
    pos_ += size;
    return true;
  }
  bool AtEnd() const { return pos_ == in_.size(); }

 private:
  const std::string& in_;
  size_t pos_ = 0;
};

std::string Payload(const core::TrackerMapSnapshot& s) {
  Writer w;
  w.Put(static_cast<int32_t>(s.frames));
  w.Put(s.map.integrations);
  w.Put(static_cast<uint64_t>(s.map.stamps.size()));
  w.PutArray(s.map.block_coords);
  w.PutArray(s.map.stamps);
  w.PutArray(s.map.tsdf);
  w.PutArray(s.map.weight);
  w.Put(static_cast<uint32_t>(s.keyframes.size()));
  for (const core::TrackerMapSnapshot::Keyframe& kf : s.keyframes) {
    w.Put(static_cast<int32_t>(kf.index));
    w.Bytes(kf.T_world_sensor.matrix().data(), 16 * sizeof(double));  // column-major
    w.Put(static_cast<int32_t>(kf.rendered.width));
    w.Put(static_cast<int32_t>(kf.rendered.height));
    w.Put(static_cast<uint64_t>(kf.rendered.range_m.size()));
    w.PutArray(kf.rendered.range_m);
    w.Put(static_cast<uint64_t>(kf.rendered.intensity.size()));
    w.PutArray(kf.rendered.intensity);
  }
  return std::move(w.out());
}

std::string ParsePayload(const std::string& payload, core::TrackerMapSnapshot* s) {
  Reader r(payload);
  int32_t frames = 0;
  uint64_t blocks = 0;
  if (!r.Get(&frames) || !r.Get(&s->map.integrations) || !r.Get(&blocks)) return "truncated header";
  if (frames <= 0) return "a frame count of " + std::to_string(frames);
  if (blocks > kMaxBlocks) return std::to_string(blocks) + " blocks";
  s->frames = frames;
  constexpr uint64_t kVoxels = core::TsdfVolume::kVoxelsPerBlock;
  if (!r.GetArray(3 * blocks, &s->map.block_coords) || !r.GetArray(blocks, &s->map.stamps) ||
      !r.GetArray(kVoxels * blocks, &s->map.tsdf) || !r.GetArray(kVoxels * blocks, &s->map.weight))
    return "truncated map";
  uint32_t keyframes = 0;
  if (!r.Get(&keyframes)) return "truncated keyframe count";
  if (keyframes > kMaxKeyframes) return std::to_string(keyframes) + " keyframes";
  s->keyframes.resize(keyframes);
  for (core::TrackerMapSnapshot::Keyframe& kf : s->keyframes) {
    int32_t index = 0, width = 0, height = 0;
    uint64_t ranges = 0, intensities = 0;
    if (!r.Get(&index) || !r.Bytes(kf.T_world_sensor.matrix().data(), 16 * sizeof(double)) ||
        !r.Get(&width) || !r.Get(&height) || !r.Get(&ranges))
      return "truncated keyframe";
    if (index < 0 || index >= frames) return "keyframe " + std::to_string(index);
    if (width < 1 || width > kMaxSide || height < 1 || height > kMaxSide ||
        ranges != static_cast<uint64_t>(width) * static_cast<uint64_t>(height))
      return "a keyframe render of " + std::to_string(width) + "x" + std::to_string(height) +
             " with " + std::to_string(ranges) + " ranges";
    kf.index = index;
    kf.rendered.width = width;
    kf.rendered.height = height;
    if (!r.GetArray(ranges, &kf.rendered.range_m) || !r.Get(&intensities))
      return "truncated keyframe render";
    if (intensities != 0 && intensities != ranges)
      return "a keyframe render with " + std::to_string(intensities) + " intensities";
    if (!r.GetArray(intensities, &kf.rendered.intensity)) return "truncated keyframe render";
  }
  if (!r.AtEnd()) return "bytes after the last keyframe";
  return "";
}

}  // namespace

std::string EncodeMapSnapshot(const core::TrackerMapSnapshot& snapshot) {
  return WrapMapSnapshotPayload(Payload(snapshot));
}

std::string EncodeMapSnapshotPayload(const core::TrackerMapSnapshot& snapshot) {
  return Payload(snapshot);
}

std::string WrapMapSnapshotPayload(const std::string& payload) {
  Writer w;
  w.Bytes(kMagic, sizeof kMagic);
  w.Put(kVersion);
  w.Put(static_cast<uint64_t>(payload.size()));
  w.Put(wire::Crc32c(payload.data(), payload.size()));
  std::string& out = w.out();
  const size_t header = out.size();
  out.resize(header + ZSTD_compressBound(payload.size()));
  // Level 1: a 12 MiB map compresses in ~30 ms; the weights (mostly 0 or the cap) shrink most.
  const size_t n =
      ZSTD_compress(out.data() + header, out.size() - header, payload.data(), payload.size(), 1);
  out.resize(header + (ZSTD_isError(n) ? 0 : n));  // compressing into its bound cannot fail
  return std::move(out);
}

std::string DecodeMapSnapshot(const std::string& blob, core::TrackerMapSnapshot* snapshot) {
  *snapshot = core::TrackerMapSnapshot{};
  Reader r(blob);
  char magic[4];
  uint32_t version = 0, crc = 0;
  uint64_t size = 0;
  if (!r.Bytes(magic, sizeof magic) || std::memcmp(magic, kMagic, sizeof magic) != 0)
    return "not a map snapshot";
  if (!r.Get(&version) || !r.Get(&size) || !r.Get(&crc)) return "truncated header";
  if (version != kVersion) return "format version " + std::to_string(version) + ", not 1";
  if (size > kMaxPayloadBytes) return "a payload of " + std::to_string(size) + " bytes";
  std::string payload(size, '\0');
  const size_t n = ZSTD_decompress(payload.data(), payload.size(), blob.data() + kHeaderBytes,
                                   blob.size() - kHeaderBytes);
  if (ZSTD_isError(n)) return std::string("damaged (zstd: ") + ZSTD_getErrorName(n) + ")";
  if (n != size)
    return "damaged (" + std::to_string(n) + " bytes, expected " + std::to_string(size) + ")";
  if (wire::Crc32c(payload.data(), payload.size()) != crc) return "damaged (CRC-32C mismatch)";
  std::string error = ParsePayload(payload, snapshot);
  if (!error.empty()) *snapshot = core::TrackerMapSnapshot{};
  return error;
}

}  // namespace sightline::server
