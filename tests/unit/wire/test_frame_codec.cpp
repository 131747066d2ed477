// The wire's frame codec and conversions: lossless round trips, the CRC-32C check value, and
// refusals that never allocate what a header merely claims.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/sim/dp200_noise_model.hpp"
#include "proto/wire/convert.hpp"
#include "proto/wire/crc32c.hpp"
#include "proto/wire/frame_codec.hpp"

namespace sightline::wire {
namespace {

core::RangeImage TestImage(int w, int h) {
  core::RangeImage image(w, h, /*with_intensity=*/true);
  for (int i = 0; i < w * h; ++i) {
    image.range_m[i] = i % 7 == 0 ? core::kInvalidRange : 0.5f + 0.001f * static_cast<float>(i);
    image.intensity[i] = static_cast<float>(i % 400);
  }
  image.t_capture_ns = 123456789;
  return image;
}

core::CameraModel Camera(int w, int h) {
  core::CameraModel c;
  c.width = w;
  c.height = h;
  return c;
}

TEST(Crc32c, MatchesTheStandardCheckValue) {
  EXPECT_EQ(Crc32c("123456789", 9), 0xE3069283u);  // RFC 3720's CRC-32C check value
  // Continuing over a second buffer equals one pass over both.
  EXPECT_EQ(Crc32c("6789", 4, Crc32c("12345", 5)), 0xE3069283u);
}

TEST(FrameCodec, RoundTripsBitExactlyCompressedAndRaw) {
  const core::RangeImage image = TestImage(64, 48);
  for (bool compress : {true, false}) {
    const v1::Frame frame = EncodeFrame(image, 7, compress);
    core::RangeImage decoded;
    const FrameError error = DecodeFrame(frame, Camera(64, 48), &decoded);
    ASSERT_TRUE(error.ok()) << error.message;
    EXPECT_EQ(decoded.t_capture_ns, image.t_capture_ns);
    ASSERT_EQ(decoded.range_m.size(), image.range_m.size());
    EXPECT_EQ(std::memcmp(decoded.range_m.data(), image.range_m.data(), image.range_m.size() * 4),
              0);  // NaN included: bit-exact
    EXPECT_EQ(decoded.intensity, image.intensity);
  }
  EXPECT_LT(EncodeFrame(image, 1, true).range().size(),
            EncodeFrame(image, 1, false).range().size());
}

TEST(FrameCodec, RefusesWhatDoesNotMatchWithoutTrustingTheHeader) {
  const core::RangeImage image = TestImage(16, 16);
  core::RangeImage out;
  v1::Frame f = EncodeFrame(image, 1);
  f.set_width(100000);
  EXPECT_EQ(DecodeFrame(f, Camera(16, 16), &out).code, 3);
  f = EncodeFrame(image, 1);
  EXPECT_EQ(DecodeFrame(f, Camera(32, 16), &out).code, 3);  // not the session's size
  f = EncodeFrame(image, 0);
  EXPECT_EQ(DecodeFrame(f, Camera(16, 16), &out).code, 3);  // seq 0
  f = EncodeFrame(image, 1, /*compress=*/false);
  f.mutable_intensity()->resize(10);
  EXPECT_EQ(DecodeFrame(f, Camera(16, 16), &out).code, 3);
  f = EncodeFrame(image, 1, /*compress=*/false);
  f.mutable_range()->at(5) ^= 1;
  EXPECT_EQ(DecodeFrame(f, Camera(16, 16), &out).code, 15);  // checksum
  // A zstd frame that claims far more than the image holds is refused before decompressing.
  f = EncodeFrame(TestImage(32, 32), 1);
  EXPECT_EQ(DecodeFrame(f, Camera(16, 16), &out).code, 3);
  f = EncodeFrame(image, 1);
  f.set_range(EncodeFrame(TestImage(32, 32), 1).range());
  const FrameError big = DecodeFrame(f, Camera(16, 16), &out);
  EXPECT_EQ(big.code, 3);
  EXPECT_NE(big.message.find("decompresses to"), std::string::npos) << big.message;
}

TEST(Convert, NoiseModelAndCameraSurviveTheWire) {
  const core::NoiseModel noise = core::sim::Dp200NoiseModel();
  core::NoiseModel back;
  ASSERT_EQ(FromProto(ToProto(noise), &back), "");
  for (double intensity : {20.0, 150.0, 390.0})
    EXPECT_DOUBLE_EQ(back.Sigma(intensity, 2.0), noise.Sigma(intensity, 2.0));
  core::CameraModel camera;
  camera.fx = 100;
  camera.range_kind = core::RangeKind::kZDepth;
  core::CameraModel camera_back;
  ASSERT_EQ(FromProto(ToProto(camera), &camera_back), "");
  EXPECT_EQ(camera_back.fx, 100);
  EXPECT_EQ(camera_back.range_kind, core::RangeKind::kZDepth);
  v1::Camera bad = ToProto(camera);
  bad.set_fx(-1);
  EXPECT_NE(FromProto(bad, &camera_back), "");
}

TEST(Convert, PaperAndDefaultTrackerParametersResolve) {
  core::PipelineConfig pipeline;
  core::TrackerConfig& config = pipeline.tracker;
  v1::TrackerParameters paper;
  paper.set_method(v1::TRACKING_METHOD_PAPER);
  ASSERT_EQ(FromProto(paper, core::CameraModel{}, &pipeline), "");
  EXPECT_EQ(config.pyramid_levels, 1);
  EXPECT_FALSE(config.constant_velocity);
  EXPECT_FALSE(config.keyframes);
  ASSERT_EQ(FromProto(v1::TrackerParameters{}, core::CameraModel{}, &pipeline),
            "");  // the service default
  EXPECT_EQ(config.pyramid_levels, 3);
  EXPECT_TRUE(config.constant_velocity);
  EXPECT_TRUE(config.keyframes);
  EXPECT_TRUE(config.model);  // frame-to-model, as sightline track
  v1::TrackerParameters no_model;
  no_model.set_model(false);
  EXPECT_TRUE(Resolved(no_model).has_model());
  EXPECT_FALSE(Resolved(no_model).model());
  ASSERT_EQ(FromProto(no_model, core::CameraModel{}, &pipeline), "");
  EXPECT_FALSE(config.model);
  EXPECT_TRUE(config.keyframes);
  // The paper's method and a custom one have no map unless asked for.
  for (const v1::TrackingMethod method : {v1::TRACKING_METHOD_PAPER, v1::TRACKING_METHOD_CUSTOM}) {
    v1::TrackerParameters unset;
    unset.set_method(method);
    EXPECT_TRUE(Resolved(unset).has_model()) << method;  // every default explicit
    ASSERT_EQ(FromProto(unset, core::CameraModel{}, &pipeline), "");
    EXPECT_FALSE(config.model) << method;
  }
  // Frame-to-model when asked for is kept whatever the method.
  for (const v1::TrackingMethod method :
       {v1::TRACKING_METHOD_UNSPECIFIED, v1::TRACKING_METHOD_PAPER, v1::TRACKING_METHOD_CUSTOM}) {
    v1::TrackerParameters with_model;
    with_model.set_method(method);
    with_model.set_model(true);
    EXPECT_TRUE(Resolved(with_model).model()) << method;
    ASSERT_EQ(FromProto(with_model, core::CameraModel{}, &pipeline), "");
    EXPECT_TRUE(config.model) << method;
  }
  v1::TrackerParameters bad;
  bad.set_method(v1::TRACKING_METHOD_CUSTOM);
  bad.set_pyramid_levels(20);
  EXPECT_NE(FromProto(bad, core::CameraModel{}, &pipeline), "");
  EXPECT_EQ(ValidateSessionName("robot-1.run_2"), "");
  EXPECT_NE(ValidateSessionName("-x"), "");
  EXPECT_NE(ValidateSessionName("a b"), "");
  EXPECT_NE(ValidateSessionName(std::string(65, 'a')), "");
}

TEST(Convert, TheSampleBudgetCountsSensorPixelsAndStoredSessionsKeepTheirs) {
  core::CameraModel vga;  // a 640x480 sensor, tracked at 320x240 (one halving) by default
  vga.width = 640;
  vga.height = 480;
  core::PipelineConfig pipeline;
  core::TrackerConfig& config = pipeline.tracker;
  const v1::TrackerParameters defaults = Resolved(v1::TrackerParameters{});
  EXPECT_EQ(defaults.sample_budget(), 19200u);
  EXPECT_EQ(defaults.max_samples(), 0u);
  ASSERT_EQ(FromProto(v1::TrackerParameters{}, vga, &pipeline), "");
  EXPECT_EQ(config.icp.max_samples, 19200);
  EXPECT_EQ(core::FinestIcpConfig(config, vga, core::KinectDepthNoise()).max_samples, 4800);
  // A session stored before sample_budget, with the then default max_samples 8000 per tracked
  // level: it still samples 8000 of the 320x240 level, and 8000 of a 160x120 sensor's.
  v1::TrackerParameters stored = defaults;
  stored.set_sample_budget(0);
  stored.set_max_samples(8000);
  ASSERT_EQ(FromProto(stored, vga, &pipeline), "");
  EXPECT_EQ(config.icp.max_samples, 32000);
  EXPECT_EQ(core::FinestIcpConfig(config, vga, core::KinectDepthNoise()).max_samples, 8000);
  core::CameraModel qqvga;
  qqvga.width = 160;
  qqvga.height = 120;
  ASSERT_EQ(FromProto(stored, qqvga, &pipeline), "");
  EXPECT_EQ(core::FinestIcpConfig(config, qqvga, core::KinectDepthNoise()).max_samples, 8000);
  // The paper's method samples every pixel; a budget past 10 M is refused.
  v1::TrackerParameters paper;
  paper.set_method(v1::TRACKING_METHOD_PAPER);
  ASSERT_EQ(FromProto(paper, vga, &pipeline), "");
  EXPECT_EQ(config.icp.max_samples, 0);
  v1::TrackerParameters huge = defaults;
  huge.set_sample_budget(20'000'000);
  EXPECT_NE(FromProto(huge, vga, &pipeline).find("sample_budget"), std::string::npos);
}

}  // namespace
}  // namespace sightline::wire
