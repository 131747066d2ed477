// The tracker's motion state as sessions store it: every field round-trips, the blobs of older
// servers still load (what they lack keeps its default), and no blob a server never wrote loads.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "server/motion_state_codec.hpp"

namespace sightline::server {
namespace {

core::TrackerMotionState SomeState() {
  core::TrackerMotionState s;
  s.frames = 31;
  s.T_world_reference = core::MakePose({0.1, -0.2, 0.3}, {0.01, 0.02, -0.03});
  s.T_world_last = core::MakePose({0.4, 0.5, -0.6}, {-0.04, 0.05, 0.06});
  s.T_last_motion = core::MakePose({0.01, 0, 0.02}, {0, 0.001, 0});
  s.has_reference = true;
  s.reference_is_last = false;
  s.last_interval_ns = 150'000'000;
  s.last_tracked = false;
  s.rebuilt_at = 12;
  s.rebuilt_reference_index = 11;
  s.rebuilt_reference_is_last = true;
  s.rebuilt_last_tracked = true;
  s.T_world_rebuilt_reference = core::MakePose({-0.1, 0.2, 0.7}, {0.03, 0, 0.01});
  s.T_world_rebuilt_last = core::MakePose({0.2, 0.1, 0.9}, {0, -0.02, 0.01});
  s.last_inlier_ratio = 0.8125;
  s.typical_residual_scale = 2.375;
  return s;
}

TEST(MotionStateCodec, EveryFieldRoundTrips) {
  const core::TrackerMotionState in = SomeState();
  core::TrackerMotionState out;
  ASSERT_TRUE(LoadMotionState(SaveMotionState(in), &out));
  EXPECT_EQ(out.frames, in.frames);
  EXPECT_TRUE(out.T_world_reference.matrix() == in.T_world_reference.matrix());
  EXPECT_TRUE(out.T_world_last.matrix() == in.T_world_last.matrix());
  EXPECT_TRUE(out.T_last_motion.matrix() == in.T_last_motion.matrix());
  EXPECT_EQ(out.has_reference, in.has_reference);
  EXPECT_EQ(out.reference_is_last, in.reference_is_last);
  EXPECT_EQ(out.last_interval_ns, in.last_interval_ns);
  EXPECT_EQ(out.last_tracked, in.last_tracked);
  EXPECT_EQ(out.rebuilt_at, in.rebuilt_at);
  EXPECT_EQ(out.rebuilt_reference_index, in.rebuilt_reference_index);
  EXPECT_EQ(out.rebuilt_reference_is_last, in.rebuilt_reference_is_last);
  EXPECT_EQ(out.rebuilt_last_tracked, in.rebuilt_last_tracked);
  EXPECT_TRUE(out.T_world_rebuilt_reference.matrix() == in.T_world_rebuilt_reference.matrix());
  EXPECT_TRUE(out.T_world_rebuilt_last.matrix() == in.T_world_rebuilt_last.matrix());
  EXPECT_EQ(out.last_inlier_ratio, in.last_inlier_ratio);
  EXPECT_EQ(out.typical_residual_scale, in.typical_residual_scale);
}

// Blobs of earlier servers: V1 ended after the two flags (394 bytes), V2 after last_tracked
// (403 bytes), V3 after T_world_rebuilt_last (677 bytes), V4 after last_inlier_ratio (685).
// Their prefixes are what they stored; the rest keeps the defaults.
TEST(MotionStateCodec, OlderBlobsLoadWithDefaultsForWhatTheyLack) {
  const std::string full = SaveMotionState(SomeState());
  ASSERT_EQ(full.size(), 693u);
  core::TrackerMotionState v4;
  ASSERT_TRUE(LoadMotionState(full.substr(0, 685), &v4));
  EXPECT_EQ(v4.last_inlier_ratio, 0.8125);
  EXPECT_EQ(v4.typical_residual_scale, 0);
  core::TrackerMotionState v3;
  ASSERT_TRUE(LoadMotionState(full.substr(0, 677), &v3));
  EXPECT_EQ(v3.rebuilt_at, 12);
  EXPECT_TRUE(v3.T_world_rebuilt_last.matrix() == SomeState().T_world_rebuilt_last.matrix());
  EXPECT_EQ(v3.last_inlier_ratio, 0);
  core::TrackerMotionState v2;
  ASSERT_TRUE(LoadMotionState(full.substr(0, 403), &v2));
  EXPECT_EQ(v2.frames, 31);
  EXPECT_EQ(v2.last_interval_ns, 150'000'000);
  EXPECT_FALSE(v2.last_tracked);
  EXPECT_EQ(v2.rebuilt_at, 0);
  EXPECT_EQ(v2.rebuilt_reference_index, -1);
  EXPECT_FALSE(v2.rebuilt_reference_is_last);
  core::TrackerMotionState v1;
  ASSERT_TRUE(LoadMotionState(full.substr(0, 394), &v1));
  EXPECT_TRUE(v1.has_reference);
  EXPECT_EQ(v1.last_interval_ns, 0);
  EXPECT_TRUE(v1.last_tracked);
  EXPECT_EQ(v1.rebuilt_at, 0);
}

TEST(MotionStateCodec, BlobsNoServerWroteAreRefused) {
  const std::string full = SaveMotionState(SomeState());
  core::TrackerMotionState out;
  for (const size_t size :
       {size_t{0}, size_t{393}, size_t{395}, size_t{402}, size_t{404}, size_t{420}, size_t{676},
        size_t{678}, size_t{684}, size_t{686}, size_t{692}, size_t{694}}) {
    std::string blob = full;
    blob.resize(size, '\0');
    EXPECT_FALSE(LoadMotionState(blob, &out)) << size << " bytes";
  }
  // A rebuild point after the newest frame, or a reference at or after it.
  for (const auto& [at, reference] :
       {std::pair{32, 11}, std::pair{-1, -1}, std::pair{12, 12}, std::pair{12, -2}}) {
    core::TrackerMotionState bad = SomeState();
    bad.rebuilt_at = at;
    bad.rebuilt_reference_index = reference;
    EXPECT_FALSE(LoadMotionState(SaveMotionState(bad), &out)) << at << ", " << reference;
  }
  // A share of paired samples outside [0, 1].
  for (const double ratio : {-0.25, 1.5, std::nan("")}) {
    core::TrackerMotionState bad = SomeState();
    bad.last_inlier_ratio = ratio;
    EXPECT_FALSE(LoadMotionState(SaveMotionState(bad), &out)) << ratio;
  }
  // A typical residual scale that is negative or not finite.
  for (const double scale : {-1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    core::TrackerMotionState bad = SomeState();
    bad.typical_residual_scale = scale;
    EXPECT_FALSE(LoadMotionState(SaveMotionState(bad), &out)) << scale;
  }
}

}  // namespace
}  // namespace sightline::server
