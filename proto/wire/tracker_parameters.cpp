#include "proto/wire/tracker_parameters.hpp"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <variant>

namespace sightline::wire {
namespace {

using google::protobuf::FieldDescriptor;

// Where a tuning field lives in the core's configuration, and the range it accepts.
using Target = std::variant<double*, float*, int*, bool*, size_t*>;
struct TuningField {
  const char* name;
  double min;
  double max;
  Target (*target)(core::TrackerConfig&);
};

// Ranges: wide enough for any sensor and experiment, narrow enough that no value makes a frame's
// cost or a session's memory unbounded (iterations, keyframes, map blocks) or divides by zero.
const TuningField kTuningFields[] = {
    {"max_distance_m", 1e-4, 2,
     [](core::TrackerConfig& c) -> Target { return &c.icp.max_distance_m; }},
    {"min_normal_cos", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.icp.min_normal_cos; }},
    {"stop_translation_m", 1e-9, 0.1,
     [](core::TrackerConfig& c) -> Target { return &c.icp.stop_translation_m; }},
    {"stop_rotation_rad", 1e-9, 0.1,
     [](core::TrackerConfig& c) -> Target { return &c.icp.stop_rotation_rad; }},
    {"kernel_scale_sigmas", 0.1, 100,
     [](core::TrackerConfig& c) -> Target { return &c.icp.kernel_scale_sigmas; }},
    {"model_stride", 1, 64, [](core::TrackerConfig& c) -> Target { return &c.icp.model_stride; }},
    {"min_inliers", 6, 1e6, [](core::TrackerConfig& c) -> Target { return &c.icp.min_inliers; }},
    {"degenerate_eigen_ratio", 0, 0.5,
     [](core::TrackerConfig& c) -> Target { return &c.icp.degenerate_eigen_ratio; }},
    {"freeze_degenerate", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.icp.freeze_degenerate; }},
    {"min_incidence_cos", 0.05, 1,
     [](core::TrackerConfig& c) -> Target { return &c.icp.min_incidence_cos; }},
    {"incidence_sigma_from_noise", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.incidence_sigma_from_noise; }},
    {"noise_margin_m", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.surface.continuity.noise_margin_m; }},
    {"max_incidence_deg", 1, 89.9,
     [](core::TrackerConfig& c) -> Target { return &c.surface.continuity.max_incidence_deg; }},
    {"normal_radius_px", 0, 64,
     [](core::TrackerConfig& c) -> Target { return &c.surface.normal_radius_px; }},
    {"max_sigma_per_pitch_for_triangle_normals", 0, 100,
     [](core::TrackerConfig& c) -> Target {
       return &c.surface.max_sigma_per_pitch_for_triangle_normals;
     }},
    {"aligned_normal_radius_px", -1, 64,
     [](core::TrackerConfig& c) -> Target { return &c.aligned_normal_radius_px; }},
    {"aligned_normal_max_noise_rad", 1e-3, 1.6,
     [](core::TrackerConfig& c) -> Target { return &c.aligned_normal_max_noise_rad; }},
    {"max_width_px", 0, 4096, [](core::TrackerConfig& c) -> Target { return &c.max_width_px; }},
    {"coarse_max_iterations", 1, 1000,
     [](core::TrackerConfig& c) -> Target { return &c.coarse_max_iterations; }},
    {"coarse_budget_scales", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.coarse_budget_scales; }},
    {"keyframe_translation_m", 1e-3, 10,
     [](core::TrackerConfig& c) -> Target { return &c.keyframe_translation_m; }},
    {"keyframe_rotation_rad", 1e-3, M_PI,
     [](core::TrackerConfig& c) -> Target { return &c.keyframe_rotation_rad; }},
    {"keyframe_min_inlier_ratio", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.keyframe_min_inlier_ratio; }},
    {"recovery", 0, 1, [](core::TrackerConfig& c) -> Target { return &c.recovery; }},
    {"loss_min_inlier_ratio", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.loss_min_inlier_ratio; }},
    {"loss_max_residual_jump", 1, 1000,
     [](core::TrackerConfig& c) -> Target { return &c.loss_max_residual_jump; }},
    {"loss_max_degenerate_directions", 0, 6,
     [](core::TrackerConfig& c) -> Target { return &c.loss_max_degenerate_directions; }},
    {"recovery_keyframes", 1, 16,
     [](core::TrackerConfig& c) -> Target { return &c.recovery_keyframes; }},
    {"recovery_max_distance_scale", 1, 20,
     [](core::TrackerConfig& c) -> Target { return &c.recovery_max_distance_scale; }},
    {"recovery_turn_rad", 0, M_PI / 2,
     [](core::TrackerConfig& c) -> Target { return &c.recovery_turn_rad; }},
    {"frame_iteration_budget", 0, 100000,
     [](core::TrackerConfig& c) -> Target { return &c.frame_iteration_budget; }},
    {"continue_unconverged", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.continue_unconverged; }},
    {"wide_starts", 0, 1, [](core::TrackerConfig& c) -> Target { return &c.wide_starts; }},
    {"wide_start_below_inlier_ratio", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.wide_start_below_inlier_ratio; }},
    {"wide_start_below_inlier_drop", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.wide_start_below_inlier_drop; }},
    {"wide_start_shift_m", 0, 1,
     [](core::TrackerConfig& c) -> Target { return &c.wide_start_shift_m; }},
    {"wide_start_turn_rad", 0, M_PI / 2,
     [](core::TrackerConfig& c) -> Target { return &c.wide_start_turn_rad; }},
    {"wide_start_min_gain", 0, 10,
     [](core::TrackerConfig& c) -> Target { return &c.wide_start_min_gain; }},
    {"voxel_m", 0.002, 0.5, [](core::TrackerConfig& c) -> Target { return &c.tsdf.voxel_m; }},
    {"truncation_m", 0.004, 2,
     [](core::TrackerConfig& c) -> Target { return &c.tsdf.truncation_m; }},
    {"max_weight", 1, 10000, [](core::TrackerConfig& c) -> Target { return &c.tsdf.max_weight; }},
    {"allocation_stride_px", 0, 64,
     [](core::TrackerConfig& c) -> Target { return &c.tsdf.allocation_stride_px; }},
    {"min_range_m", 0, 100, [](core::TrackerConfig& c) -> Target { return &c.tsdf.min_range_m; }},
    {"max_range_m", 0.01, 100,
     [](core::TrackerConfig& c) -> Target { return &c.tsdf.max_range_m; }},
    // 4 KiB a block: 256 MiB at most.
    {"max_blocks", 1, 65536, [](core::TrackerConfig& c) -> Target { return &c.tsdf.max_blocks; }},
};

const FieldDescriptor* TuningDescriptor(const char* name) {
  return v1::TrackerTuning::descriptor()->FindFieldByName(name);
}

double ReadNumber(const v1::TrackerTuning& tuning, const FieldDescriptor* field) {
  const google::protobuf::Reflection* reflection = tuning.GetReflection();
  switch (field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return reflection->GetDouble(tuning, field);
    case FieldDescriptor::CPPTYPE_FLOAT:
      return reflection->GetFloat(tuning, field);
    case FieldDescriptor::CPPTYPE_UINT32:
      return reflection->GetUInt32(tuning, field);
    case FieldDescriptor::CPPTYPE_INT32:
      return reflection->GetInt32(tuning, field);
    case FieldDescriptor::CPPTYPE_BOOL:
      return reflection->GetBool(tuning, field) ? 1 : 0;
    default:
      return std::nan("");
  }
}

void WriteNumber(double value, const FieldDescriptor* field, v1::TrackerTuning* tuning) {
  const google::protobuf::Reflection* reflection = tuning->GetReflection();
  switch (field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return reflection->SetDouble(tuning, field, value);
    case FieldDescriptor::CPPTYPE_FLOAT:
      return reflection->SetFloat(tuning, field, static_cast<float>(value));
    case FieldDescriptor::CPPTYPE_UINT32:
      return reflection->SetUInt32(tuning, field, static_cast<uint32_t>(value));
    case FieldDescriptor::CPPTYPE_INT32:
      return reflection->SetInt32(tuning, field, static_cast<int32_t>(value));
    case FieldDescriptor::CPPTYPE_BOOL:
      return reflection->SetBool(tuning, field, value != 0);
    default:
      return;
  }
}

std::string FormatRange(const TuningField& f) {
  char text[96];
  std::snprintf(text, sizeof text, "%g..%g", f.min, f.max);
  return text;
}

std::string ApplyTuning(const v1::TrackerTuning& tuning, core::TrackerConfig* config) {
  for (const TuningField& f : kTuningFields) {
    const FieldDescriptor* field = TuningDescriptor(f.name);
    if (!tuning.GetReflection()->HasField(tuning, field)) continue;
    const double value = ReadNumber(tuning, field);
    const bool integral = field->cpp_type() != FieldDescriptor::CPPTYPE_DOUBLE &&
                          field->cpp_type() != FieldDescriptor::CPPTYPE_FLOAT;
    if (!(value >= f.min && value <= f.max))  // NaN fails too
      return std::string("tracker.tuning.") + f.name + " must be within " + FormatRange(f) +
             (integral ? "" : " (a finite number)");
    std::visit(
        [value](auto* target) { *target = static_cast<std::decay_t<decltype(*target)>>(value); },
        f.target(*config));
  }
  switch (tuning.kernel()) {
    case v1::ROBUST_KERNEL_UNSPECIFIED:
      break;
    case v1::ROBUST_KERNEL_NONE:
      config->icp.kernel = core::RobustKernel::kNone;
      break;
    case v1::ROBUST_KERNEL_HUBER:
      config->icp.kernel = core::RobustKernel::kHuber;
      break;
    case v1::ROBUST_KERNEL_TUKEY:
      config->icp.kernel = core::RobustKernel::kTukey;
      break;
    case v1::ROBUST_KERNEL_CAUCHY:
      config->icp.kernel = core::RobustKernel::kCauchy;
      break;
    default:
      return "tracker.tuning.kernel: unknown kernel " + std::to_string(tuning.kernel());
  }
  if (config->tsdf.truncation_m < 2 * config->tsdf.voxel_m)
    return "tracker.tuning.truncation_m must be at least twice voxel_m";
  if (config->tsdf.min_range_m >= config->tsdf.max_range_m)
    return "tracker.tuning.min_range_m must be below max_range_m";
  return "";
}

v1::TrackerTuning TuningOf(const core::TrackerConfig& config) {
  v1::TrackerTuning tuning;
  core::TrackerConfig copy = config;  // the targets point into a mutable config
  for (const TuningField& f : kTuningFields) {
    const double value =
        std::visit([](auto* target) { return static_cast<double>(*target); }, f.target(copy));
    WriteNumber(value, TuningDescriptor(f.name), &tuning);
  }
  switch (config.icp.kernel) {
    case core::RobustKernel::kNone:
      tuning.set_kernel(v1::ROBUST_KERNEL_NONE);
      break;
    case core::RobustKernel::kHuber:
      tuning.set_kernel(v1::ROBUST_KERNEL_HUBER);
      break;
    case core::RobustKernel::kTukey:
      tuning.set_kernel(v1::ROBUST_KERNEL_TUKEY);
      break;
    case core::RobustKernel::kCauchy:
      tuning.set_kernel(v1::ROBUST_KERNEL_CAUCHY);
      break;
  }
  return tuning;
}

v1::Weighting WeightingOf(core::Weighting weighting) {
  switch (weighting) {
    case core::Weighting::kNone:
      return v1::WEIGHTING_NONE;
    case core::Weighting::kInverseSigma:
      return v1::WEIGHTING_INVERSE_SIGMA;
    case core::Weighting::kInverseVariance:
      return v1::WEIGHTING_INVERSE_VARIANCE;
  }
  return v1::WEIGHTING_UNSPECIFIED;
}

// The given tuning's fields over the method's.
v1::TrackerTuning MergedTuning(const core::PipelineConfig& base, const v1::TrackerTuning& given) {
  v1::TrackerTuning tuning = TuningOf(base.tracker);
  tuning.MergeFrom(given);
  return tuning;
}

}  // namespace

std::optional<TuningRange> TuningRangeOf(std::string_view field) {
  for (const TuningField& f : kTuningFields)
    if (field == f.name) return TuningRange{f.min, f.max};
  return std::nullopt;
}

v1::TrackerParameters ToProto(const core::PipelineConfig& config) {
  v1::TrackerParameters p;
  p.set_method(v1::TRACKING_METHOD_CUSTOM);
  p.set_weighting(WeightingOf(config.tracker.icp.weighting));
  p.set_pyramid_levels(static_cast<uint32_t>(config.tracker.pyramid_levels));
  p.set_motion_prior(config.tracker.constant_velocity);
  p.set_keyframes(config.tracker.keyframes);
  p.set_sample_budget(static_cast<uint32_t>(config.tracker.icp.max_samples));
  p.set_max_iterations(static_cast<uint32_t>(config.tracker.icp.max_iterations));
  p.set_mesh_every(static_cast<uint32_t>(config.mesh.every));
  p.set_mesh_width(static_cast<uint32_t>(config.mesh.width_px));
  p.set_model(config.tracker.model);
  *p.mutable_tuning() = TuningOf(config.tracker);
  return p;
}

v1::TrackerParameters DefaultTrackerParameters() {
  // The measurements behind each choice: docs/registration.md and docs/benchmarks.md; a restart
  // fuses the map again from the stored frames (docs/server.md).
  return ToProto(core::DefaultPipelineConfig());
}

v1::TrackerParameters Resolved(const v1::TrackerParameters& in) {
  v1::TrackerParameters p = in;
  const core::PipelineConfig base = in.method() == v1::TRACKING_METHOD_PAPER
                                        ? core::PaperPipelineConfig()
                                        : core::DefaultPipelineConfig();
  if (in.method() == v1::TRACKING_METHOD_UNSPECIFIED) {
    p = DefaultTrackerParameters();
    if (in.mesh_every() > 0) p.set_mesh_every(in.mesh_every());
    if (in.mesh_width() > 0) p.set_mesh_width(in.mesh_width());
    if (in.has_model()) p.set_model(in.model());
    *p.mutable_tuning() = MergedTuning(base, in.tuning());
    return p;
  }
  p.set_model(in.has_model() && in.model());
  if (in.method() == v1::TRACKING_METHOD_PAPER) {
    p.set_weighting(v1::WEIGHTING_INVERSE_SIGMA);
    p.set_pyramid_levels(1);
    p.set_motion_prior(false);
    p.set_keyframes(false);
    p.set_max_samples(0);
    p.set_sample_budget(0);
    p.set_max_iterations(30);
  }
  if (p.weighting() == v1::WEIGHTING_UNSPECIFIED) p.set_weighting(v1::WEIGHTING_INVERSE_SIGMA);
  if (p.pyramid_levels() == 0) p.set_pyramid_levels(1);
  if (p.max_iterations() == 0) p.set_max_iterations(30);
  if (p.mesh_every() == 0) p.set_mesh_every(static_cast<uint32_t>(base.mesh.every));
  if (p.mesh_width() == 0) p.set_mesh_width(static_cast<uint32_t>(base.mesh.width_px));
  *p.mutable_tuning() = MergedTuning(base, in.tuning());
  return p;
}

std::string FromProto(const v1::TrackerParameters& in, const core::CameraModel& camera,
                      core::PipelineConfig* out) {
  const v1::TrackerParameters p = Resolved(in);
  if (p.method() != v1::TRACKING_METHOD_PAPER && p.method() != v1::TRACKING_METHOD_CUSTOM)
    return "tracker: unknown method " + std::to_string(p.method());
  if (p.pyramid_levels() > 8) return "tracker: pyramid_levels must be 1..8";
  if (p.max_iterations() > 1000) return "tracker: max_iterations must be 1..1000";
  if (p.max_samples() > 10'000'000) return "tracker: max_samples must be at most 10000000";
  if (p.sample_budget() > 10'000'000) return "tracker: sample_budget must be at most 10000000";
  if (p.mesh_every() > 1'000'000) return "tracker: mesh_every must be at most 1000000";
  if (p.mesh_width() > 4096) return "tracker: mesh_width must be at most 4096";
  core::PipelineConfig config = p.method() == v1::TRACKING_METHOD_PAPER
                                    ? core::PaperPipelineConfig()
                                    : core::DefaultPipelineConfig();
  const std::string tuning_error = ApplyTuning(p.tuning(), &config.tracker);
  if (!tuning_error.empty()) return tuning_error;
  switch (p.weighting()) {
    case v1::WEIGHTING_NONE:
      config.tracker.icp.weighting = core::Weighting::kNone;
      break;
    case v1::WEIGHTING_INVERSE_SIGMA:
      config.tracker.icp.weighting = core::Weighting::kInverseSigma;
      break;
    case v1::WEIGHTING_INVERSE_VARIANCE:
      config.tracker.icp.weighting = core::Weighting::kInverseVariance;
      break;
    default:
      return "tracker: unknown weighting " + std::to_string(p.weighting());
  }
  config.tracker.pyramid_levels = static_cast<int>(p.pyramid_levels());
  config.tracker.constant_velocity = p.motion_prior();
  config.tracker.keyframes = p.keyframes();
  config.tracker.icp.max_samples = static_cast<int>(p.sample_budget());
  if (p.sample_budget() == 0 && p.max_samples() > 0) {
    // Stored before sample_budget: max_samples counted the tracked level's pixels, which are
    // the sensor's / 4^halvings (core::FinestIcpConfig divides by that again).
    const int64_t sensor_pixels = static_cast<int64_t>(p.max_samples())
                                  << (2 * core::TrackedHalvings(config.tracker, camera));
    config.tracker.icp.max_samples =
        static_cast<int>(std::min<int64_t>(sensor_pixels, 1'000'000'000));
  }
  config.tracker.icp.max_iterations = static_cast<int>(p.max_iterations());
  config.tracker.model = p.model();
  config.mesh.every = static_cast<int>(p.mesh_every());
  config.mesh.width_px = static_cast<int>(p.mesh_width());
  *out = config;
  return "";
}

std::string TrackerParametersFromJson(const std::string& json, v1::TrackerParameters* out) {
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  v1::TrackerParameters parsed;
  const auto status = google::protobuf::util::JsonStringToMessage(json, &parsed, options);
  if (!status.ok()) {
    // The parser's message may end in lines that point into the text: one line is enough.
    std::string message(status.message());
    message = message.substr(0, message.find('\n'));
    return message.empty() ? "not a TrackerParameters JSON document" : message;
  }
  *out = std::move(parsed);
  return "";
}

std::string TrackerParametersToJson(const v1::TrackerParameters& parameters) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string text;
  (void)google::protobuf::util::MessageToJsonString(parameters, &text, options);
  return text;
}

}  // namespace sightline::wire
