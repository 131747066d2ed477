#include "server/sqlite_db.hpp"

namespace sightline::server {

std::unique_ptr<Db> Db::Open(const std::string& path, bool create, bool read_only,
                             std::string* error, const DbOptions& options) {
  sqlite3* raw = nullptr;
  int flags = SQLITE_OPEN_NOMUTEX;
  flags |= read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  if (create && !read_only) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags,
                                 options.vfs.empty() ? nullptr : options.vfs.c_str());
  if (rc != SQLITE_OK) {
    *error = path + ": " + (raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc));
    sqlite3_close(raw);
    return nullptr;
  }
  std::unique_ptr<Db> db(new Db(raw));
  sqlite3_extended_result_codes(raw, 1);
  sqlite3_progress_handler(raw, 1000, &Db::ProgressHandler, db.get());
  // reliability.md §2: WAL, FULL (an ack lets the robot delete its copy), 5 s busy timeout.
  std::string e = db->Exec("PRAGMA busy_timeout=5000; PRAGMA foreign_keys=ON;");
  if (e.empty() && !read_only)
    e = db->Exec(options.synchronous_full ? "PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL; "
                                            "PRAGMA journal_size_limit=67108864;"
                                          : "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; "
                                            "PRAGMA journal_size_limit=67108864;");
  if (!e.empty()) {
    *error = path + ": " + e;
    return nullptr;
  }
  return db;
}

Db::~Db() { sqlite3_close_v2(db_); }

std::string Db::Exec(std::string_view sql) {
  char* message = nullptr;
  const std::string text(sql);
  if (sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &message) == SQLITE_OK) return "";
  std::string error = message ? message : sqlite3_errmsg(db_);
  sqlite3_free(message);
  return error;
}

Statement Db::Prepare(std::string_view sql) { return Statement(db_, sql); }

void Db::SetDeadline(std::chrono::steady_clock::time_point deadline) { deadline_ = deadline; }

int Db::ProgressHandler(void* self) {
  return std::chrono::steady_clock::now() > static_cast<Db*>(self)->deadline_ ? 1 : 0;
}

Statement::Statement(sqlite3* db, std::string_view sql) : db_(db) {
  if (sqlite3_prepare_v2(db, sql.data(), static_cast<int>(sql.size()), &stmt_, nullptr) !=
      SQLITE_OK)
    stmt_ = nullptr;
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement::Statement(Statement&& other) noexcept : db_(other.db_), stmt_(other.stmt_) {
  other.stmt_ = nullptr;
}

Statement& Statement::Bind(int index, int64_t value) {
  sqlite3_bind_int64(stmt_, index, value);
  return *this;
}
Statement& Statement::Bind(int index, double value) {
  sqlite3_bind_double(stmt_, index, value);
  return *this;
}
Statement& Statement::Bind(int index, std::string_view text) {
  sqlite3_bind_text(stmt_, index, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  return *this;
}
Statement& Statement::BindBlob(int index, const void* data, size_t size) {
  // A zero-length blob is still a blob (not NULL): SQLite wants a non-null pointer for that.
  static const char kEmpty = 0;
  sqlite3_bind_blob64(stmt_, index, size ? data : &kEmpty, size, SQLITE_TRANSIENT);
  return *this;
}
Statement& Statement::BindNull(int index) {
  sqlite3_bind_null(stmt_, index);
  return *this;
}

int Statement::Step() { return stmt_ ? sqlite3_step(stmt_) : SQLITE_MISUSE; }

std::string Statement::Run() {
  if (!stmt_) return std::string("prepare failed: ") + sqlite3_errmsg(db_);
  int rc;
  while ((rc = sqlite3_step(stmt_)) == SQLITE_ROW) {
  }
  return rc == SQLITE_DONE ? "" : sqlite3_errmsg(db_);
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

std::string Statement::Text(int column) const {
  const auto* p = sqlite3_column_text(stmt_, column);
  return p ? std::string(reinterpret_cast<const char*>(p),
                         static_cast<size_t>(sqlite3_column_bytes(stmt_, column)))
           : std::string();
}

std::string Statement::Blob(int column) const {
  const void* p = sqlite3_column_blob(stmt_, column);
  return p ? std::string(static_cast<const char*>(p),
                         static_cast<size_t>(sqlite3_column_bytes(stmt_, column)))
           : std::string();
}

Transaction::Transaction(Db& db) : db_(db) {
  error_ = db_.Exec("BEGIN IMMEDIATE");
  open_ = error_.empty();
}

Transaction::~Transaction() {
  if (open_) db_.Exec("ROLLBACK");
}

std::string Transaction::Commit() {
  if (!open_) return error_.empty() ? "no transaction" : error_;
  const std::string e = db_.Exec("COMMIT");
  if (e.empty()) open_ = false;
  return e;
}

}  // namespace sightline::server
