// The request checks' ranges: each value the black-box probe used to crash the server or corrupt
// its store (issue 32, findings 1 and 2) is refused with INVALID_ARGUMENT, and the edges of each
// range still pass.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "core/noise_model.hpp"
#include "proto/wire/convert.hpp"
#include "server/request_checks.hpp"

namespace sightline::server {
namespace {

constexpr int kInvalidArgument = 3;

// A 640x480 Kinect-class session, valid as it stands.
v1::CreateSessionRequest KinectSession() {
  v1::CreateSessionRequest request;
  request.set_name("probe");
  request.mutable_sensor()->set_name("kinect");
  *request.mutable_sensor()->mutable_camera() = wire::ToProto(core::TumKinectCamera());
  *request.mutable_sensor()->mutable_noise() = wire::ToProto(core::KinectDepthNoise());
  return request;
}

RequestCheck CreateWith(void (*edit)(v1::Camera*)) {
  v1::CreateSessionRequest request = KinectSession();
  edit(request.mutable_sensor()->mutable_camera());
  core::PipelineConfig config;
  return CheckCreateSession(request, &config);
}

TEST(RequestChecks, ValidSessionPasses) {
  core::PipelineConfig config;
  const RequestCheck check = CheckCreateSession(KinectSession(), &config);
  EXPECT_TRUE(check.ok()) << check.message;
}

TEST(RequestChecks, NoiseModelsAndNamesAreTakenWithinTheirRangesOnly) {
  // The probe stored 100k-knot noise models and 1 MB names; each is refused, and the edges pass.
  auto dp200 = [] {
    v1::CreateSessionRequest request = KinectSession();
    v1::NoiseModel* noise = request.mutable_sensor()->mutable_noise();
    noise->set_kind(v1::NOISE_KIND_INTENSITY);
    noise->set_min_intensity(10);
    noise->set_max_intensity(4000);
    noise->set_min_sigma_m(1e-4);
    for (const double intensity : {10.0, 4000.0}) {
      noise->add_bias_intensity_knots(intensity);
      noise->add_bias_m(0.0);
    }
    return request;
  };
  auto with_knots = [&](int knots, double sigma_m) {
    v1::CreateSessionRequest request = dp200();
    v1::NoiseModel* noise = request.mutable_sensor()->mutable_noise();
    for (int k = 0; k < knots; ++k) {
      noise->add_sigma_intensity_knots(10.0 + k);
      noise->add_sigma_m(sigma_m);
    }
    return request;
  };
  core::PipelineConfig config;
  EXPECT_TRUE(CheckCreateSession(with_knots(256, 0.01), &config).ok());
  EXPECT_TRUE(CheckCreateSession(with_knots(2, 10.0), &config).ok());
  for (const v1::CreateSessionRequest& bad : {with_knots(257, 0.01), with_knots(100000, 0.01),
                                              with_knots(2, 11.0), with_knots(2, std::nan(""))}) {
    const RequestCheck check = CheckCreateSession(bad, &config);
    EXPECT_EQ(check.code, kInvalidArgument) << bad.sensor().noise().sigma_m_size();
    EXPECT_NE(check.message.find("noise"), std::string::npos) << check.message;
  }
  v1::CreateSessionRequest infinite = with_knots(2, 0.01);
  infinite.mutable_sensor()->mutable_noise()->set_max_intensity(INFINITY);
  EXPECT_EQ(CheckCreateSession(infinite, &config).code, kInvalidArgument);
  v1::CreateSessionRequest depth = KinectSession();
  depth.mutable_sensor()->mutable_noise()->set_depth_sigma_a_m(1e6);
  EXPECT_EQ(CheckCreateSession(depth, &config).code, kInvalidArgument);
  v1::CreateSessionRequest named = KinectSession();
  named.mutable_sensor()->set_name(std::string(256, 'n'));
  EXPECT_TRUE(CheckCreateSession(named, &config).ok());
  named.mutable_sensor()->set_name(std::string(1 << 20, 'n'));
  EXPECT_EQ(CheckCreateSession(named, &config).code, kInvalidArgument);
  named.set_name(std::string(1 << 20, 'n'));
  EXPECT_EQ(CheckCreateSession(named, &config).code, kInvalidArgument);
}

TEST(RequestChecks, TrackerTuningIsTakenWithinItsRangesOnly) {
  // What a tenant could ask of the server's CPU and memory through a session's parameters.
  v1::CreateSessionRequest request = KinectSession();
  request.mutable_tracker()->mutable_tuning()->set_recovery_keyframes(2);
  core::PipelineConfig config;
  ASSERT_TRUE(CheckCreateSession(request, &config).ok());
  EXPECT_EQ(config.tracker.recovery_keyframes, 2);
  for (auto edit : std::initializer_list<void (*)(v1::TrackerTuning*)>{
           [](v1::TrackerTuning* t) { t->set_max_blocks(1u << 30); },
           [](v1::TrackerTuning* t) { t->set_frame_iteration_budget(1u << 31); },
           [](v1::TrackerTuning* t) { t->set_recovery_keyframes(100000); },
           [](v1::TrackerTuning* t) { t->set_voxel_m(0); },
           [](v1::TrackerTuning* t) { t->set_max_distance_m(std::nan("")); },
           [](v1::TrackerTuning* t) { t->set_kernel(static_cast<v1::RobustKernel>(7)); }}) {
    v1::CreateSessionRequest bad = KinectSession();
    edit(bad.mutable_tracker()->mutable_tuning());
    const RequestCheck check = CheckCreateSession(bad, &config);
    EXPECT_EQ(check.code, kInvalidArgument) << bad.tracker().tuning().DebugString();
    EXPECT_NE(check.message.find("tracker.tuning."), std::string::npos) << check.message;
  }
}

TEST(RequestChecks, AbsurdIntrinsicsAreRefused) {
  // The probe's values: each crashed the server at a session's second frame.
  for (auto edit : std::initializer_list<void (*)(v1::Camera*)>{
           [](v1::Camera* c) { c->set_fx(1e12); },
           [](v1::Camera* c) { c->set_fx(1e20); },
           [](v1::Camera* c) { c->set_fx(1e308); },
           [](v1::Camera* c) { c->set_fy(1e12); },
           [](v1::Camera* c) { c->set_cx(1e12); },
           [](v1::Camera* c) { c->set_cx(-1e12); },
           [](v1::Camera* c) { c->set_cy(1e20); },
           [](v1::Camera* c) { c->set_fx(1e-3); },  // a 180 deg field of view, or nearly
           [](v1::Camera* c) { c->set_cy(-1); },
       }) {
    const RequestCheck check = CreateWith(edit);
    EXPECT_EQ(check.code, kInvalidArgument) << check.message;
    EXPECT_NE(check.message.find("camera"), std::string::npos) << check.message;
  }
}

TEST(RequestChecks, IntrinsicsAtTheRangesEdgesPass) {
  for (auto edit : std::initializer_list<void (*)(v1::Camera*)>{
           [](v1::Camera* c) { c->set_fx(30); },     // ~169 deg across 640 px
           [](v1::Camera* c) { c->set_fx(36000); },  // ~1 deg
           [](v1::Camera* c) { c->set_cx(0); },
           [](v1::Camera* c) { c->set_cy(480); },
       }) {
    const RequestCheck check = CreateWith(edit);
    EXPECT_TRUE(check.ok()) << check.message;
  }
}

TEST(RequestChecks, SeqsBeyondTheStoresRangeAreRefused) {
  v1::Frame frame;
  frame.set_seq(kMaxSeq);
  EXPECT_TRUE(CheckFrame(frame).ok());
  // The probe's seqs: above INT64_MAX they were stored as negative numbers.
  for (const uint64_t seq : {kMaxSeq + 1, uint64_t{INT64_MAX}, uint64_t{1} << 63,
                             (uint64_t{1} << 63) + 5, UINT64_MAX, uint64_t{0}}) {
    frame.set_seq(seq);
    EXPECT_EQ(CheckFrame(frame).code, kInvalidArgument) << seq;
  }
}

TEST(RequestChecks, NegativeCaptureTimesAreRefused) {
  // Issue 32, finding 6: such poses were stored, and then missing from every export.
  v1::Frame frame;
  frame.set_seq(1);
  frame.set_capture_time_ns(0);
  EXPECT_TRUE(CheckFrame(frame).ok());
  frame.set_capture_time_ns(-1);
  EXPECT_EQ(CheckFrame(frame).code, kInvalidArgument);
  frame.set_capture_time_ns(INT64_MIN);
  EXPECT_EQ(CheckFrame(frame).code, kInvalidArgument);
}

TEST(RequestChecks, GapsBeyondTheStoresRangeAreRefused) {
  v1::Gap gap;
  gap.set_from_seq(2);
  gap.set_to_seq(kMaxSeq);
  EXPECT_TRUE(CheckGap(gap).ok());
  gap.set_to_seq(UINT64_MAX - 4);  // the probe's Gap{2, 2^64 - 5}
  EXPECT_EQ(CheckGap(gap).code, kInvalidArgument);
  gap.set_to_seq(1);  // ends before it starts
  EXPECT_EQ(CheckGap(gap).code, kInvalidArgument);
}

TEST(RequestChecks, BootEpochsBeyondTheStoresRangeAreRefused) {
  v1::Hello hello;
  hello.set_boot_epoch(kMaxBootEpoch);
  EXPECT_TRUE(CheckHello(hello).ok());
  hello.set_boot_epoch(kMaxBootEpoch + 1);
  EXPECT_EQ(CheckHello(hello).code, kInvalidArgument);
}

}  // namespace
}  // namespace sightline::server
