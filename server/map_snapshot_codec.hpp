#pragma once
// core::TrackerMapSnapshot as a session stores it (map_snapshots.data): the map's blocks and the
// newest keyframes' renders, so that a restarted server fuses only the frames since the snapshot
// (docs/storage.md). The blob is "SLMS", a format version, the payload's size and CRC-32C, then
// the payload compressed with zstd; numbers in host byte order (the server's own files).
#include <string>

#include "core/tracker.hpp"

namespace sightline::server {

std::string EncodeMapSnapshot(const core::TrackerMapSnapshot& snapshot);
// Its two steps: the uncompressed payload, and the blob around a payload (header, zstd).
std::string EncodeMapSnapshotPayload(const core::TrackerMapSnapshot& snapshot);
std::string WrapMapSnapshotPayload(const std::string& payload);
// Empty on success; otherwise what is wrong (damaged, truncated, a format this server does not
// know, sizes that do not add up), and *snapshot must not be used.
std::string DecodeMapSnapshot(const std::string& blob, core::TrackerMapSnapshot* snapshot);

}  // namespace sightline::server
