// A tracker's map snapshot as sessions store it (map_snapshots.data): a real one round-trips bit
// for bit, and a damaged, truncated or foreign blob is refused with a reason, never half-read.
#include <gtest/gtest.h>

#include <cstring>

#include "core/range_correction.hpp"
#include "core/sim/dp200_simulator.hpp"
#include "core/sim/scenes.hpp"
#include "core/sim/sim_trajectories.hpp"
#include "server/map_snapshot_codec.hpp"

namespace sightline::server {
namespace {

// The default tracker's snapshot after 12 frames of the simulated robot run (with intensities).
core::TrackerMapSnapshot RobotRunSnapshot() {
  const core::sim::Scene room = core::sim::FurnishedRoom(/*seed=*/7);
  core::sim::Dp200Config sensor;
  sensor.exposure = 3.0;
  core::sim::Dp200Simulator dp200(sensor);
  const core::Trajectory truth = core::sim::RobotRunTrajectory();
  core::Tracker tracker(sensor.camera, sensor.noise, core::DefaultTrackerConfig());
  for (int i = 0; i < 12; ++i)
    tracker.Track(
        core::CorrectRange(dp200.Capture(room, truth[i].T_world_sensor), sensor.noise).image);
  return *tracker.MapSnapshot();
}

bool SameFloats(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(MapSnapshotCodec, ARealSnapshotRoundTripsBitForBit) {
  const core::TrackerMapSnapshot in = RobotRunSnapshot();
  ASSERT_GT(in.map.stamps.size(), 10u);
  ASSERT_FALSE(in.keyframes.empty());
  ASSERT_FALSE(in.keyframes.back().rendered.intensity.empty());
  const std::string blob = EncodeMapSnapshot(in);
  // The weights (mostly 0 or whole counts) compress well: well under the raw size.
  const size_t raw = in.map.tsdf.size() * 8;
  EXPECT_LT(blob.size(), raw * 3 / 4) << "raw map " << raw << " bytes";
  core::TrackerMapSnapshot out;
  ASSERT_EQ(DecodeMapSnapshot(blob, &out), "");
  EXPECT_EQ(out.frames, 12);
  EXPECT_EQ(out.map.integrations, in.map.integrations);
  EXPECT_EQ(out.map.block_coords, in.map.block_coords);
  EXPECT_EQ(out.map.stamps, in.map.stamps);
  EXPECT_TRUE(SameFloats(out.map.tsdf, in.map.tsdf));
  EXPECT_TRUE(SameFloats(out.map.weight, in.map.weight));
  ASSERT_EQ(out.keyframes.size(), in.keyframes.size());
  for (size_t k = 0; k < in.keyframes.size(); ++k) {
    EXPECT_EQ(out.keyframes[k].index, in.keyframes[k].index);
    EXPECT_TRUE(out.keyframes[k].T_world_sensor.matrix() ==
                in.keyframes[k].T_world_sensor.matrix());
    EXPECT_EQ(out.keyframes[k].rendered.width, in.keyframes[k].rendered.width);
    EXPECT_EQ(out.keyframes[k].rendered.height, in.keyframes[k].rendered.height);
    EXPECT_TRUE(SameFloats(out.keyframes[k].rendered.range_m, in.keyframes[k].rendered.range_m));
    EXPECT_TRUE(
        SameFloats(out.keyframes[k].rendered.intensity, in.keyframes[k].rendered.intensity));
  }
}

TEST(MapSnapshotCodec, RefusesWhatItDidNotWrite) {
  const std::string blob = EncodeMapSnapshot(RobotRunSnapshot());
  core::TrackerMapSnapshot out;
  EXPECT_EQ(DecodeMapSnapshot("", &out), "not a map snapshot");
  EXPECT_EQ(DecodeMapSnapshot("XLMS" + blob.substr(4), &out), "not a map snapshot");
  EXPECT_EQ(DecodeMapSnapshot(blob.substr(0, 10), &out), "truncated header");
  std::string version = blob;
  version[4] = 2;
  EXPECT_EQ(DecodeMapSnapshot(version, &out), "format version 2, not 1");
  std::string huge = blob;
  huge[15] = 0x7f;  // the payload size's top byte
  EXPECT_NE(DecodeMapSnapshot(huge, &out).find("a payload of"), std::string::npos);
  EXPECT_NE(DecodeMapSnapshot(blob.substr(0, blob.size() - 1), &out).find("damaged"),
            std::string::npos);
  // A flipped bit in the compressed data: zstd's own check or the CRC-32C catches it.
  for (const size_t at : {blob.size() / 3, blob.size() / 2, blob.size() - 8}) {
    std::string flipped = blob;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x10);
    EXPECT_NE(DecodeMapSnapshot(flipped, &out).find("damaged"), std::string::npos) << at;
    EXPECT_EQ(out.frames, 0) << "a refused blob left a half-read snapshot";
  }
  // Well-formed but impossible: a keyframe past the frames covered.
  core::TrackerMapSnapshot bad = RobotRunSnapshot();
  bad.keyframes.back().index = bad.frames;
  EXPECT_EQ(DecodeMapSnapshot(EncodeMapSnapshot(bad), &out),
            "keyframe " + std::to_string(bad.frames));
  bad = RobotRunSnapshot();
  bad.keyframes.back().rendered.intensity.pop_back();
  EXPECT_NE(DecodeMapSnapshot(EncodeMapSnapshot(bad), &out).find("intensities"), std::string::npos);
}

}  // namespace
}  // namespace sightline::server
