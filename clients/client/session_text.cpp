#include "clients/client/session_text.hpp"

#include <google/protobuf/descriptor.h>

#include <algorithm>
#include <cctype>
#include <cstdio>

#include "clients/client/time_text.hpp"

namespace sightline::client {
namespace {

namespace pb = google::protobuf;

std::string Number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

bool EndsWith(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Times since the Unix epoch by this API's naming (types.proto: "seconds as int64 nanoseconds
// since the Unix epoch").
bool IsEpochTime(const pb::FieldDescriptor& field) {
  return field.cpp_type() == pb::FieldDescriptor::CPPTYPE_INT64 &&
         (EndsWith(field.name(), "_time_ns") || EndsWith(field.name(), "_unix_ns"));
}

std::string EnumText(const pb::EnumDescriptor& type, int number) {
  const pb::EnumValueDescriptor* value = type.FindValueByNumber(number);
  return value ? EnumValueText(type.name(), value->name()) : std::to_string(number);
}

// The value of a singular scalar field, or of element `index` of a repeated one.
std::string ScalarText(const pb::Message& m, const pb::FieldDescriptor& f, int index) {
  const pb::Reflection& r = *m.GetReflection();
  const bool rep = f.is_repeated();
  switch (f.cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
      return std::to_string(rep ? r.GetRepeatedInt32(m, &f, index) : r.GetInt32(m, &f));
    case pb::FieldDescriptor::CPPTYPE_INT64: {
      const int64_t v = rep ? r.GetRepeatedInt64(m, &f, index) : r.GetInt64(m, &f);
      return IsEpochTime(f) && v != 0 ? std::to_string(v) + " (" + UtcText(v) + ")"
                                      : std::to_string(v);
    }
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      return std::to_string(rep ? r.GetRepeatedUInt32(m, &f, index) : r.GetUInt32(m, &f));
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return std::to_string(rep ? r.GetRepeatedUInt64(m, &f, index) : r.GetUInt64(m, &f));
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return Number(rep ? r.GetRepeatedDouble(m, &f, index) : r.GetDouble(m, &f));
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      return Number(rep ? r.GetRepeatedFloat(m, &f, index) : r.GetFloat(m, &f));
    case pb::FieldDescriptor::CPPTYPE_BOOL:
      return (rep ? r.GetRepeatedBool(m, &f, index) : r.GetBool(m, &f)) ? "true" : "false";
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      return EnumText(*f.enum_type(),
                      rep ? r.GetRepeatedEnumValue(m, &f, index) : r.GetEnumValue(m, &f));
    case pb::FieldDescriptor::CPPTYPE_STRING: {
      const std::string v = rep ? r.GetRepeatedString(m, &f, index) : r.GetString(m, &f);
      return v.empty() ? "\"\"" : v;
    }
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
  return "?";
}

void AppendFields(const pb::Message& m, const std::string& prefix,
                  std::vector<std::pair<std::string, std::string>>* lines) {
  const pb::Descriptor& d = *m.GetDescriptor();
  const pb::Reflection& r = *m.GetReflection();
  for (int i = 0; i < d.field_count(); ++i) {
    const pb::FieldDescriptor& f = *d.field(i);
    const std::string key = prefix + f.name();
    const bool message = f.cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE;
    if (f.is_repeated()) {
      const int n = r.FieldSize(m, &f);
      if (message) {
        for (int k = 0; k < n; ++k)
          AppendFields(r.GetRepeatedMessage(m, &f, k), key + "[" + std::to_string(k) + "].", lines);
        if (n == 0) lines->push_back({key, "[]"});
        continue;
      }
      std::string values;
      for (int k = 0; k < n; ++k) values += (k > 0 ? ", " : "") + ScalarText(m, f, k);
      lines->push_back({key, n == 0 ? "[]" : values});
    } else if (message) {
      AppendFields(r.GetMessage(m, &f), key + ".", lines);
    } else {
      lines->push_back({key, ScalarText(m, f, 0)});
    }
  }
}

std::string Pad(const std::string& s, size_t width, bool right) {
  if (s.size() >= width) return s;
  const std::string fill(width - s.size(), ' ');
  return right ? fill + s : s + fill;
}

}  // namespace

std::string EnumValueText(const std::string& enum_type_name, const std::string& value_name) {
  // SessionState -> SESSION_STATE_
  std::string prefix;
  for (size_t i = 0; i < enum_type_name.size(); ++i) {
    const char c = enum_type_name[i];
    if (i > 0 && std::isupper(static_cast<unsigned char>(c))) prefix += '_';
    prefix += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  prefix += '_';
  std::string text = value_name.rfind(prefix, 0) == 0 && value_name.size() > prefix.size()
                         ? value_name.substr(prefix.size())
                         : value_name;
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

std::vector<std::pair<std::string, std::string>> FieldLines(const pb::Message& message) {
  std::vector<std::pair<std::string, std::string>> lines;
  AppendFields(message, "", &lines);
  return lines;
}

std::string FieldText(const pb::Message& message) {
  const auto lines = FieldLines(message);
  size_t width = 0;
  for (const auto& [key, value] : lines) width = std::max(width, key.size() + 1);
  std::string out;
  for (const auto& [key, value] : lines) out += Pad(key + ":", width + 1, false) + value + "\n";
  return out;
}

std::string SessionTable(const v1::ListSessionsResponse& response) {
  const std::vector<std::string> header = {"NAME",     "STATE",  "REGISTERED",        "FAILED",
                                           "REJECTED", "PATH_M", "LAST_CAPTURE (UTC)"};
  const std::vector<bool> right = {false, false, true, true, true, true, false};
  std::vector<std::vector<std::string>> rows = {header};
  for (const v1::Session& s : response.sessions()) {
    char path[32];
    std::snprintf(path, sizeof path, "%.3f", s.stats().path_length_m());
    rows.push_back({s.name(), EnumText(*v1::SessionState_descriptor(), s.state()),
                    std::to_string(s.stats().frames_registered()),
                    std::to_string(s.stats().frames_failed()),
                    std::to_string(s.stats().frames_rejected()), path,
                    UtcText(s.stats().last_capture_time_ns())});
  }
  std::vector<size_t> widths(header.size(), 0);
  for (const auto& row : rows)
    for (size_t c = 0; c < row.size(); ++c) widths[c] = std::max(widths[c], row[c].size());
  std::string out;
  for (const auto& row : rows) {
    std::string line;
    for (size_t c = 0; c < row.size(); ++c) {
      if (c > 0) line += "  ";
      line += c + 1 == row.size() ? row[c] : Pad(row[c], widths[c], right[c]);
    }
    out += line + "\n";
  }
  return out;
}

}  // namespace sightline::client
