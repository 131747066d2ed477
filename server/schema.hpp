#pragma once
// The database schema (docs/storage.md describes every table and column) and its migrations.
#include <string>

#include "server/sqlite_db.hpp"

namespace sightline::server {

inline constexpr int kSchemaVersion = 7;

// Brings a database to kSchemaVersion, one migration per transaction. A database newer than this
// server is refused (the error says so). "" on success.
std::string MigrateSchema(Db& db);

}  // namespace sightline::server
