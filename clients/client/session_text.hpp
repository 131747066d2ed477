#pragma once
// Sessions as text: the `sessions list` table and every field of one session.
#include <google/protobuf/message.h>

#include <string>
#include <utility>
#include <vector>

#include "sightline/v1/sessions.pb.h"

namespace sightline::client {

// A header line and one row per session: name, state, frames registered / failed / rejected,
// path length (m), last capture time (UTC); columns aligned, lines ending with '\n'.
std::string SessionTable(const v1::ListSessionsResponse& response);

// Every field of `message`, nested messages flattened into dotted keys
// ("sensor.camera.fx"), fields at their zero value included, in declaration order. Enum values
// without their type's prefix, lower case ("open" for SESSION_STATE_OPEN); repeated fields as
// comma-separated lists; *_ns times since the epoch followed by their UTC time.
std::vector<std::pair<std::string, std::string>> FieldLines(
    const google::protobuf::Message& message);

// FieldLines as "key: value" lines with the values aligned.
std::string FieldText(const google::protobuf::Message& message);

// "SESSION_STATE_OPEN" of enum SessionState -> "open"; names without the prefix only lowered.
std::string EnumValueText(const std::string& enum_type_name, const std::string& value_name);

}  // namespace sightline::client
