// A session's stored map snapshot (server::DecodeMapSnapshot). Input: the first byte's bit 0
// picks the blob itself (the header, zstd and CRC checks); otherwise the rest is a payload that
// the harness wraps with a valid header and CRC, so that mutations reach the payload's parser.
// Checks: a decoded snapshot's sizes agree (3 coordinates, a stamp and 512 distances and weights
// per block; keyframe renders of width x height ranges, their intensities none or as many);
// TsdfVolume::SetState either refuses it or holds exactly it (State() gives it back); it
// re-encodes to a blob that decodes to the same; a refused blob leaves an empty snapshot.
#include "core/tsdf_volume.hpp"
#include "fuzz/fuzz_support.hpp"
#include "server/map_snapshot_codec.hpp"

using namespace sightline;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  const std::string blob = (data[0] & 1) ? rest : server::WrapMapSnapshotPayload(rest);
  core::TrackerMapSnapshot snapshot;
  const std::string error = server::DecodeMapSnapshot(blob, &snapshot);
  if (!error.empty()) {
    FUZZ_CHECK(snapshot.frames == 0 && snapshot.map.stamps.empty() && snapshot.keyframes.empty());
    return 0;
  }
  const size_t blocks = snapshot.map.stamps.size();
  FUZZ_CHECK(snapshot.frames > 0);
  FUZZ_CHECK(snapshot.map.block_coords.size() == 3 * blocks);
  FUZZ_CHECK(snapshot.map.tsdf.size() == blocks * core::TsdfVolume::kVoxelsPerBlock);
  FUZZ_CHECK(snapshot.map.weight.size() == blocks * core::TsdfVolume::kVoxelsPerBlock);
  for (const core::TrackerMapSnapshot::Keyframe& kf : snapshot.keyframes) {
    FUZZ_CHECK(kf.index >= 0 && kf.index < snapshot.frames);
    FUZZ_CHECK(kf.rendered.range_m.size() ==
               static_cast<size_t>(kf.rendered.width) * static_cast<size_t>(kf.rendered.height));
    FUZZ_CHECK(kf.rendered.intensity.empty() ||
               kf.rendered.intensity.size() == kf.rendered.range_m.size());
  }
  core::TsdfVolume volume{core::TsdfConfig{}};
  if (volume.SetState(snapshot.map)) {
    const core::TsdfState back = volume.State();
    FUZZ_CHECK(back.block_coords == snapshot.map.block_coords);
    FUZZ_CHECK(back.stamps == snapshot.map.stamps);
    FUZZ_CHECK(back.integrations == snapshot.map.integrations);
    FUZZ_CHECK(back.tsdf == snapshot.map.tsdf && back.weight == snapshot.map.weight);
  } else {
    FUZZ_CHECK(volume.block_count() == 0);  // refused: unchanged
  }
  core::TrackerMapSnapshot again;
  FUZZ_CHECK(server::DecodeMapSnapshot(server::EncodeMapSnapshot(snapshot), &again).empty());
  FUZZ_CHECK(server::EncodeMapSnapshotPayload(again) == server::EncodeMapSnapshotPayload(snapshot));
  return 0;
}
