#pragma once
// v1::TrackerParameters <-> core::PipelineConfig: what a session stores and `sightline track
// --config FILE` reads (the same schema, so any offline run can be repeated as a service
// session), with the ranges the server enforces on what clients send.
#include <optional>
#include <string>
#include <string_view>

#include "core/camera_model.hpp"
#include "core/tracking_pipeline.hpp"
#include "sightline/v1/types.pb.h"

namespace sightline::wire {

// The pipeline a session's parameters ask for, for a sensor of `camera` size: the method's
// configuration (TRACKING_METHOD_UNSPECIFIED: the service default, DefaultTrackerParameters;
// PAPER: the paper's tracker), then the fields set, then the tuning's. A legacy max_samples
// (sample_budget 0) keeps its per-tracked-level meaning. Empty when usable; otherwise what is
// wrong, the field named.
std::string FromProto(const v1::TrackerParameters& in, const core::CameraModel& camera,
                      core::PipelineConfig* out);
// Every parameter of `config` spelled out (method CUSTOM, every tuning field set): FromProto
// gives `config` back.
v1::TrackerParameters ToProto(const core::PipelineConfig& config);
// The service default, spelled out (what a session with method UNSPECIFIED runs).
v1::TrackerParameters DefaultTrackerParameters();
// The same parameters with every default made explicit, as stored and reported.
v1::TrackerParameters Resolved(const v1::TrackerParameters& in);

// The range a numeric TrackerTuning field accepts (inclusive), by field name; nullopt for a
// name that is not one.
struct TuningRange {
  double min = 0;
  double max = 0;
};
std::optional<TuningRange> TuningRangeOf(std::string_view field);

// TrackerParameters as a JSON document (protobuf's JSON mapping, field names as in the .proto).
// Unknown fields are errors: a misspelt parameter must not be silently ignored.
std::string TrackerParametersFromJson(const std::string& json, v1::TrackerParameters* out);
std::string TrackerParametersToJson(const v1::TrackerParameters& parameters);

}  // namespace sightline::wire
