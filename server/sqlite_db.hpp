#pragma once
// RAII over the SQLite C API: a connection, prepared statements with bound parameters, and a
// transaction that rolls back unless committed. Errors come back as strings, never exceptions.
#include <sqlite3.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace sightline::server {

class Statement;

// How a connection is opened beyond the defaults. Both fields exist for the fault tests
// (tests/fault, docs/reliability-tests.md); production code leaves them alone.
struct DbOptions {
  std::string vfs;               // SQLite VFS by name; "" = the default ("unix")
  bool synchronous_full = true;  // false = synchronous=NORMAL: the power-loss negative control
};

class Db {
 public:
  // Opens (creating when `create`) the database file with the connection settings every
  // Sightline connection uses: WAL, synchronous=FULL, busy_timeout 5 s, foreign keys.
  static std::unique_ptr<Db> Open(const std::string& path, bool create, bool read_only,
                                  std::string* error, const DbOptions& options = {});
  ~Db();
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  // Runs statements without results; "" on success, else SQLite's message.
  std::string Exec(std::string_view sql);
  Statement Prepare(std::string_view sql);
  std::string LastError() const { return sqlite3_errmsg(db_); }
  int64_t LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }
  int Changes() const { return sqlite3_changes(db_); }
  sqlite3* raw() const { return db_; }

  // Statements started after this interrupt themselves once `deadline` passes (query budget).
  void SetDeadline(std::chrono::steady_clock::time_point deadline);

 private:
  explicit Db(sqlite3* db) : db_(db) {}
  static int ProgressHandler(void* self);
  sqlite3* db_;
  std::chrono::steady_clock::time_point deadline_ = std::chrono::steady_clock::time_point::max();
};

class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  bool ok() const { return stmt_ != nullptr; }
  // Parameters are 1-based, as in SQLite.
  Statement& Bind(int index, int64_t value);
  Statement& Bind(int index, double value);
  Statement& Bind(int index, std::string_view text);
  Statement& BindBlob(int index, const void* data, size_t size);
  Statement& BindBlob(int index, std::string_view bytes) {
    return BindBlob(index, bytes.data(), bytes.size());
  }
  Statement& BindNull(int index);

  // SQLITE_ROW, SQLITE_DONE or an error code.
  int Step();
  // Steps to completion; "" on success.
  std::string Run();
  void Reset();

  int64_t Int(int column) const { return sqlite3_column_int64(stmt_, column); }
  double Double(int column) const { return sqlite3_column_double(stmt_, column); }
  bool IsNull(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }
  std::string Text(int column) const;
  std::string Blob(int column) const;

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

// BEGIN IMMEDIATE ... COMMIT; rolls back when destroyed uncommitted.
class Transaction {
 public:
  explicit Transaction(Db& db);
  ~Transaction();
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  std::string Commit();

 private:
  Db& db_;
  bool open_ = false;
  std::string error_;
};

}  // namespace sightline::server
