#pragma once
// The HTTP gateway's JSON documents (docs/http.md): sessions, statistics, poses. Numbers stay
// numbers; times are given in seconds (`t`, a double) and, exactly, in nanoseconds as integers
// (`*_ns`; JavaScript rounds those beyond 2^53, so browsers should use `t`).
#include <nlohmann/json.hpp>
#include <vector>

#include "sightline/v1/types.pb.h"

namespace sightline::server {

nlohmann::json HealthJson(const v1::PoseHealth& health);
nlohmann::json PoseJson(const v1::Pose& pose);
nlohmann::json StatsJson(const v1::SessionStats& stats);
// The session with its sensor, tracker parameters and statistics.
nlohmann::json SessionJson(const v1::Session& session);
nlohmann::json TrajectoryJson(const std::string& session, const std::vector<v1::Pose>& poses);

}  // namespace sightline::server
