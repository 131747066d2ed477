#pragma once
// A session's fused surface in the store: one surface_chunks row per TSDF block with surface
// (core::SurfacePiece), its bounds in the surface_bounds R*Tree. The session worker replaces the
// pieces that changed; map queries read those in a box and weld them.
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/surface_extraction.hpp"
#include "server/sqlite_db.hpp"

namespace sightline::server {

// The pieces that changed since the last record, and the blocks whose piece went away.
struct SurfaceRecord {
  int64_t session_id = 0;
  std::vector<core::SurfacePiece> changed;
  std::vector<uint64_t> removed;
};

// Inside the caller's transaction. "" or the error.
std::string ApplySurface(Db& db, const SurfaceRecord& record);
std::string LoadSurfacePieces(Db& db, int64_t session_id,
                              const std::optional<Eigen::AlignedBox3f>& box,
                              std::vector<core::SurfacePiece>* out);
// Removes every chunk of the session (Store::DeleteSession).
std::string DeleteSurface(Db& db, int64_t session_id);

}  // namespace sightline::server
