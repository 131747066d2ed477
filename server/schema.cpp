#include "server/schema.hpp"

#include <vector>

namespace sightline::server {
namespace {

// Migration i takes the schema from version i to i + 1. Never edit a released one: append.
const std::vector<const char*> kMigrations = {
    R"sql(
CREATE TABLE sessions (
  id              INTEGER PRIMARY KEY,
  uuid            TEXT NOT NULL UNIQUE,
  name            TEXT NOT NULL UNIQUE,
  state           TEXT NOT NULL CHECK (state IN ('open', 'closed')),
  created_unix_ns INTEGER NOT NULL,
  updated_unix_ns INTEGER NOT NULL,
  retention       TEXT NOT NULL CHECK (retention IN ('all', 'keyframes', 'none')),
  sensor          BLOB NOT NULL,
  sensor_text     TEXT NOT NULL,
  tracker         BLOB NOT NULL,
  tracker_text    TEXT NOT NULL,
  tracker_state   BLOB,
  reference_frame_index INTEGER,
  last_frame_index      INTEGER
);
CREATE TABLE frames (
  id              INTEGER PRIMARY KEY,
  session_id      INTEGER NOT NULL REFERENCES sessions(id),
  epoch           INTEGER NOT NULL,
  seq             INTEGER NOT NULL,
  frame_index     INTEGER,
  capture_time_ns INTEGER NOT NULL,
  status          TEXT NOT NULL CHECK (status IN ('registered', 'rejected')),
  reject_reason   TEXT,
  width           INTEGER NOT NULL,
  height          INTEGER NOT NULL,
  crc32c          INTEGER NOT NULL,
  encoding        INTEGER,
  range_data      BLOB,
  intensity_data  BLOB,
  UNIQUE (session_id, epoch, seq)
);
CREATE UNIQUE INDEX frames_by_index ON frames(session_id, frame_index) WHERE frame_index IS NOT NULL;
CREATE TABLE poses (
  frame_id        INTEGER PRIMARY KEY REFERENCES frames(id),
  session_id      INTEGER NOT NULL REFERENCES sessions(id),
  frame_index     INTEGER NOT NULL,
  epoch           INTEGER NOT NULL,
  seq             INTEGER NOT NULL,
  capture_time_ns INTEGER NOT NULL,
  tx REAL NOT NULL, ty REAL NOT NULL, tz REAL NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  tracked         INTEGER NOT NULL,
  converged       INTEGER NOT NULL,
  keyframe        INTEGER NOT NULL,
  iterations      INTEGER NOT NULL,
  inliers         INTEGER NOT NULL,
  rms_residual_m  REAL NOT NULL,
  min_eigen_ratio REAL NOT NULL,
  degenerate      INTEGER NOT NULL,
  icp_ms          REAL NOT NULL,
  information     BLOB NOT NULL
);
CREATE INDEX poses_by_time ON poses(session_id, capture_time_ns);
CREATE INDEX poses_by_index ON poses(session_id, frame_index);
CREATE TABLE keyframes (
  frame_id        INTEGER PRIMARY KEY REFERENCES frames(id),
  session_id      INTEGER NOT NULL REFERENCES sessions(id),
  frame_index     INTEGER NOT NULL
);
CREATE TABLE gaps (
  id              INTEGER PRIMARY KEY,
  session_id      INTEGER NOT NULL REFERENCES sessions(id),
  epoch           INTEGER NOT NULL,
  from_seq        INTEGER NOT NULL,
  to_seq          INTEGER NOT NULL,
  declared_by     TEXT NOT NULL CHECK (declared_by IN ('agent', 'server')),
  recorded_unix_ns INTEGER NOT NULL
);
CREATE INDEX gaps_by_session ON gaps(session_id, epoch);
CREATE TABLE meshes (
  id              INTEGER PRIMARY KEY,
  session_id      INTEGER NOT NULL REFERENCES sessions(id),
  frame_id        INTEGER NOT NULL REFERENCES frames(id),
  vertex_count    INTEGER NOT NULL,
  triangle_count  INTEGER NOT NULL,
  positions       BLOB NOT NULL,
  normals         BLOB NOT NULL,
  triangles       BLOB NOT NULL
);
CREATE INDEX meshes_by_session ON meshes(session_id);
CREATE VIRTUAL TABLE mesh_bounds USING rtree(id, min_x, max_x, min_y, max_y, min_z, max_z);
)sql",
    // 1 -> 2: tenants and bearer tokens (docs/security.md). Sessions from before belong to
    // tenant 'default' with no owner (any ingest principal of that tenant may continue them).
    R"sql(
ALTER TABLE sessions ADD COLUMN tenant TEXT NOT NULL DEFAULT 'default';
ALTER TABLE sessions ADD COLUMN owner TEXT NOT NULL DEFAULT '';
CREATE INDEX sessions_by_tenant ON sessions(tenant);
CREATE TABLE tokens (
  id              INTEGER PRIMARY KEY,
  sha256          TEXT NOT NULL UNIQUE,
  tenant          TEXT NOT NULL,
  scopes          TEXT NOT NULL,
  name            TEXT NOT NULL,
  created_unix_ns INTEGER NOT NULL,
  expires_unix_ns INTEGER NOT NULL,
  revoked_unix_ns INTEGER
);
)sql",
    // 2 -> 3: each pose also as the tracker held it, the 4x4 matrix's 16 doubles (column-major,
    // host order), so that a restart fuses the map again at exactly these poses (docs/server.md).
    // NULL for poses stored before: such a session's map is rebuilt from two frames.
    R"sql(
ALTER TABLE poses ADD COLUMN world_sensor BLOB;
)sql",
    // 3 -> 4: the newest snapshot of each session's map (server/map_snapshot_codec.hpp), so that
    // a restart fuses only the frames since instead of every frame (docs/storage.md).
    R"sql(
CREATE TABLE map_snapshots (
  session_id       INTEGER PRIMARY KEY REFERENCES sessions(id),
  frames           INTEGER NOT NULL,
  recorded_unix_ns INTEGER NOT NULL,
  data             BLOB NOT NULL
);
)sql",
    // 4 -> 5: the rest of each pose's health (v1::PoseHealth lost, reanchored, samples), so that
    // a restarted server reports the lost stretches and the inlier ratios it reported before.
    // 0 for poses stored before (not known then).
    R"sql(
ALTER TABLE poses ADD COLUMN lost INTEGER NOT NULL DEFAULT 0;
ALTER TABLE poses ADD COLUMN reanchored INTEGER NOT NULL DEFAULT 0;
ALTER TABLE poses ADD COLUMN samples INTEGER NOT NULL DEFAULT 0;
)sql",
    // 5 -> 6: per-tenant storage quotas (server/tenant_quota.hpp), set with `sightline-server
    // quota`; a tenant without a row has the server's --tenant-max-* defaults.
    R"sql(
CREATE TABLE tenant_quotas (
  tenant           TEXT PRIMARY KEY,
  max_sessions     INTEGER NOT NULL,
  max_stored_bytes INTEGER NOT NULL,
  updated_unix_ns  INTEGER NOT NULL
);
)sql",
    // 6 -> 7: each session's fused surface (core/surface_extraction.hpp), one row per TSDF block
    // with surface, replaced as the map changes; surface_bounds is its R*Tree (docs/storage.md).
    R"sql(
CREATE TABLE surface_chunks (
  id              INTEGER PRIMARY KEY,
  session_id      INTEGER NOT NULL REFERENCES sessions(id),
  block_key       INTEGER NOT NULL,
  vertex_count    INTEGER NOT NULL,
  triangle_count  INTEGER NOT NULL,
  edges           BLOB NOT NULL,
  positions       BLOB NOT NULL,
  normals         BLOB NOT NULL,
  triangles       BLOB NOT NULL,
  UNIQUE (session_id, block_key)
);
CREATE VIRTUAL TABLE surface_bounds USING rtree(id, min_x, max_x, min_y, max_y, min_z, max_z);
)sql",
};

}  // namespace

std::string MigrateSchema(Db& db) {
  std::string error =
      db.Exec("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
  if (!error.empty()) return error;
  for (;;) {
    Transaction tx(db);
    if (!tx.ok()) return tx.error();
    int version = 0;
    Statement q = db.Prepare("SELECT version FROM schema_version");
    if (q.Step() == SQLITE_ROW) version = static_cast<int>(q.Int(0));
    if (version > kSchemaVersion)
      return "the database has schema version " + std::to_string(version) +
             ", newer than this server's " + std::to_string(kSchemaVersion) +
             ": use a newer sightline-server";
    if (version == kSchemaVersion) return "";
    error = db.Exec(kMigrations[static_cast<size_t>(version)]);
    if (error.empty())
      error = db.Exec(version == 0 ? "INSERT INTO schema_version (version) VALUES (1)"
                                   : "UPDATE schema_version SET version = version + 1");
    if (error.empty()) error = tx.Commit();
    if (!error.empty())
      return "migrating the schema to version " + std::to_string(version + 1) + ": " + error;
  }
}

}  // namespace sightline::server
