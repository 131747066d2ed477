#pragma once
// Vectors of plain numbers as SQLite blobs: the elements' bytes in host order (the store's
// documented layout, docs/storage.md).
#include <cstring>
#include <string>
#include <vector>

namespace sightline::server {

template <typename T>
std::string PackVector(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

template <typename T>
std::vector<T> UnpackVector(const std::string& bytes) {
  std::vector<T> v(bytes.size() / sizeof(T));
  std::memcpy(v.data(), bytes.data(), v.size() * sizeof(T));
  return v;
}

}  // namespace sightline::server
