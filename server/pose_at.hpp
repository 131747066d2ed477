#pragma once
// The pose of a session at a time t, interpolated between the stored poses around t (slerp for
// the rotation, linear for the translation): Maps.GetPoseAt and the HTTP gateway's /pose.
#include <cstdint>
#include <string>

#include "server/store.hpp"
#include "sightline/v1/types.pb.h"

namespace sightline::server {

struct PoseAt {
  int code = 0;         // google.rpc.Code: 0, OUT_OF_RANGE (no pose on one side of t) or INTERNAL
  std::string message;  // for INTERNAL: the storage error as the store gave it
  v1::Pose pose;        // health and keys of the nearer stored pose
  uint64_t before_seq = 0;
  uint64_t after_seq = 0;
  bool ok() const { return code == 0; }
};

PoseAt FindPoseAt(const Store& store, int64_t session_id, int64_t t_ns);

// The interpolation itself: a at s = 0, b at s = 1.
v1::Pose InterpolatePose(const v1::Pose& a, const v1::Pose& b, int64_t t_ns);

}  // namespace sightline::server
