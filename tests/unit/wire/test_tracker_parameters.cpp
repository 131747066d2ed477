// TrackerParameters <-> core::PipelineConfig: every tuning field maps to its own core parameter,
// both ways, within its range; JSON files round-trip; bad values are refused by name.
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "proto/wire/tracker_parameters.hpp"

namespace sightline::wire {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::util::MessageDifferencer;

const google::protobuf::Descriptor* Tuning() { return v1::TrackerTuning::descriptor(); }

double Get(const v1::TrackerTuning& t, const FieldDescriptor* f) {
  const auto* r = t.GetReflection();
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return r->GetDouble(t, f);
    case FieldDescriptor::CPPTYPE_FLOAT:
      return r->GetFloat(t, f);
    case FieldDescriptor::CPPTYPE_UINT32:
      return r->GetUInt32(t, f);
    case FieldDescriptor::CPPTYPE_INT32:
      return r->GetInt32(t, f);
    case FieldDescriptor::CPPTYPE_BOOL:
      return r->GetBool(t, f);
    default:
      return std::nan("");
  }
}

void Set(v1::TrackerTuning* t, const FieldDescriptor* f, double v) {
  const auto* r = t->GetReflection();
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return r->SetDouble(t, f, v);
    case FieldDescriptor::CPPTYPE_FLOAT:
      return r->SetFloat(t, f, static_cast<float>(v));
    case FieldDescriptor::CPPTYPE_UINT32:
      return r->SetUInt32(t, f, static_cast<uint32_t>(v));
    case FieldDescriptor::CPPTYPE_INT32:
      return r->SetInt32(t, f, static_cast<int32_t>(v));
    case FieldDescriptor::CPPTYPE_BOOL:
      return r->SetBool(t, f, v != 0);
    default:
      return;
  }
}

bool Integral(const FieldDescriptor* f) {
  return f->cpp_type() != FieldDescriptor::CPPTYPE_DOUBLE &&
         f->cpp_type() != FieldDescriptor::CPPTYPE_FLOAT;
}

TEST(TrackerParameters, EveryTuningFieldHasARange) {
  for (int i = 0; i < Tuning()->field_count(); ++i) {
    const FieldDescriptor* f = Tuning()->field(i);
    if (f->name() == "kernel") continue;  // an enum: every value is named
    const std::optional<TuningRange> range = TuningRangeOf(f->name());
    ASSERT_TRUE(range) << f->name() << " is not converted";
    EXPECT_LT(range->min, range->max) << f->name();
  }
  EXPECT_FALSE(TuningRangeOf("no_such_field"));
}

TEST(TrackerParameters, TheDefaultAndThePaperRoundTrip) {
  for (const core::PipelineConfig& config :
       {core::DefaultPipelineConfig(), core::PaperPipelineConfig()}) {
    const v1::TrackerParameters spelled = ToProto(config);
    core::PipelineConfig back;
    ASSERT_EQ(FromProto(spelled, core::CameraModel{}, &back), "");
    EXPECT_TRUE(MessageDifferencer::Equals(ToProto(back), spelled))
        << ToProto(back).DebugString() << "\nvs\n"
        << spelled.DebugString();
    EXPECT_EQ(back.tracker.model, config.tracker.model);
    EXPECT_EQ(back.tracker.pyramid_levels, config.tracker.pyramid_levels);
    EXPECT_EQ(back.tracker.recovery, config.tracker.recovery);
    EXPECT_EQ(back.tracker.icp.kernel, config.tracker.icp.kernel);
    EXPECT_EQ(back.tracker.aligned_normal_radius_px, config.tracker.aligned_normal_radius_px);
    EXPECT_EQ(back.mesh.every, config.mesh.every);
  }
  // The service default is the core's, and a session that asks for nothing gets it.
  core::PipelineConfig unspecified;
  ASSERT_EQ(FromProto(v1::TrackerParameters{}, core::CameraModel{}, &unspecified), "");
  EXPECT_TRUE(
      MessageDifferencer::Equals(ToProto(unspecified), ToProto(core::DefaultPipelineConfig())));
  EXPECT_TRUE(
      MessageDifferencer::Equals(Resolved(v1::TrackerParameters{}), DefaultTrackerParameters()));
}

TEST(TrackerParameters, EachTuningFieldReachesItsOwnParameter) {
  // A value other than the default's, set alone, comes back alone: no two fields share a
  // parameter and none is dropped on the way.
  const v1::TrackerParameters base = DefaultTrackerParameters();
  for (int i = 0; i < Tuning()->field_count(); ++i) {
    const FieldDescriptor* f = Tuning()->field(i);
    if (f->name() == "kernel") continue;
    const TuningRange range = *TuningRangeOf(f->name());
    const double now = Get(base.tuning(), f);
    double other = now == range.max ? range.min : range.max;
    if (f->name() == "truncation_m") other = 1.0;  // at least twice voxel_m
    if (f->name() == "voxel_m") other = 0.02;      // at most half truncation_m
    if (f->name() == "min_range_m") other = 1.0;   // below max_range_m
    if (f->name() == "max_range_m") other = 5.0;   // above min_range_m
    if (!Integral(f) && f->name() != "voxel_m" && f->name() != "truncation_m" &&
        f->name() != "min_range_m" && f->name() != "max_range_m")
      other = now == range.max ? (range.min + range.max) / 2 : (now + range.max) / 2;
    ASSERT_NE(other, now) << f->name();
    v1::TrackerParameters changed = base;
    Set(changed.mutable_tuning(), f, other);
    core::PipelineConfig config;
    ASSERT_EQ(FromProto(changed, core::CameraModel{}, &config), "") << f->name();
    const v1::TrackerParameters back = ToProto(config);
    EXPECT_NEAR(Get(back.tuning(), f), Get(changed.tuning(), f), 1e-6) << f->name();
    v1::TrackerParameters expected = changed;
    MessageDifferencer differ;
    differ.set_float_comparison(MessageDifferencer::APPROXIMATE);
    EXPECT_TRUE(differ.Compare(back, expected)) << f->name() << " moved another parameter";
  }
  v1::TrackerParameters tukey = base;
  tukey.mutable_tuning()->set_kernel(v1::ROBUST_KERNEL_TUKEY);
  core::PipelineConfig config;
  ASSERT_EQ(FromProto(tukey, core::CameraModel{}, &config), "");
  EXPECT_EQ(config.tracker.icp.kernel, core::RobustKernel::kTukey);
}

TEST(TrackerParameters, ValuesOutOfRangeAreRefusedByName) {
  for (int i = 0; i < Tuning()->field_count(); ++i) {
    const FieldDescriptor* f = Tuning()->field(i);
    if (f->name() == "kernel" || f->cpp_type() == FieldDescriptor::CPPTYPE_BOOL) continue;
    const TuningRange range = *TuningRangeOf(f->name());
    std::vector<double> bad = {range.max + (Integral(f) ? 1 : range.max)};
    if (range.min > 0 || f->cpp_type() == FieldDescriptor::CPPTYPE_INT32)
      bad.push_back(Integral(f) ? range.min - 1 : range.min / 2 - 1e-9);
    if (!Integral(f)) bad.push_back(std::numeric_limits<double>::quiet_NaN());
    for (const double value : bad) {
      if (f->cpp_type() == FieldDescriptor::CPPTYPE_UINT32 && value < 0) continue;
      v1::TrackerParameters p;
      Set(p.mutable_tuning(), f, value);
      core::PipelineConfig config;
      const std::string error = FromProto(p, core::CameraModel{}, &config);
      EXPECT_NE(error.find(f->name()), std::string::npos)
          << f->name() << " = " << value << ": " << error;
    }
  }
  v1::TrackerParameters kernel;
  kernel.mutable_tuning()->set_kernel(static_cast<v1::RobustKernel>(99));
  core::PipelineConfig config;
  EXPECT_NE(FromProto(kernel, core::CameraModel{}, &config).find("kernel"), std::string::npos);
}

TEST(TrackerParameters, JsonFilesRoundTripAndUnknownFieldsAreRefused) {
  const v1::TrackerParameters spelled = ToProto(core::DefaultPipelineConfig());
  v1::TrackerParameters read;
  ASSERT_EQ(TrackerParametersFromJson(TrackerParametersToJson(spelled), &read), "");
  EXPECT_TRUE(MessageDifferencer::Equals(read, spelled));
  // A file naming only what it changes: the method's values for the rest.
  ASSERT_EQ(TrackerParametersFromJson(R"({"tuning": {"recovery_keyframes": 2}})", &read), "");
  core::PipelineConfig config;
  ASSERT_EQ(FromProto(read, core::CameraModel{}, &config), "");
  EXPECT_EQ(config.tracker.recovery_keyframes, 2);
  EXPECT_TRUE(config.tracker.model);
  EXPECT_EQ(config.tracker.pyramid_levels, core::DefaultTrackerConfig().pyramid_levels);
  ASSERT_EQ(TrackerParametersFromJson(R"({"method": "TRACKING_METHOD_PAPER"})", &read), "");
  ASSERT_EQ(FromProto(read, core::CameraModel{}, &config), "");
  EXPECT_EQ(config.tracker.pyramid_levels, 1);
  EXPECT_FALSE(config.tracker.recovery);
  const v1::TrackerParameters untouched = read;
  for (const char* bad : {R"({"tuning": {"recovery_keyframe": 2}})", R"({"pyramid": 3})",
                          R"({"tuning": {"voxel_m": "fine"}})", "{", "", "[]"}) {
    const std::string error = TrackerParametersFromJson(bad, &read);
    EXPECT_NE(error, "") << bad;
    EXPECT_EQ(error.find('\n'), std::string::npos) << bad;
    EXPECT_TRUE(MessageDifferencer::Equals(read, untouched)) << bad << " changed the output";
  }
}

}  // namespace
}  // namespace sightline::wire
