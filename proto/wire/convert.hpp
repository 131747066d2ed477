#pragma once
// v1 messages <-> core types, with the validation the server applies to what clients send.
#include <string>

#include "core/camera_model.hpp"
#include "core/noise_model.hpp"
#include "core/tracker.hpp"
#include "proto/wire/tracker_parameters.hpp"
#include "sightline/v1/types.pb.h"

namespace sightline::wire {

v1::Camera ToProto(const core::CameraModel& camera);
v1::NoiseModel ToProto(const core::NoiseModel& noise);

// Empty when the message is usable; otherwise what is wrong (field named).
std::string FromProto(const v1::Camera& in, core::CameraModel* out);
std::string FromProto(const v1::NoiseModel& in, core::NoiseModel* out);
std::string ValidateSensor(const v1::SensorDescription& sensor);

// A tracked frame as a pose message (information matrix included when asked).
v1::Pose ToPose(const core::TrackedFrame& frame, uint64_t epoch, uint64_t seq, double icp_ms,
                bool with_information);
Eigen::Isometry3d FromPose(const v1::Pose& pose);

// Session names: 1..64 of [A-Za-z0-9._-], not starting with '.' or '-'. Empty when valid.
std::string ValidateSessionName(const std::string& name);

}  // namespace sightline::wire
