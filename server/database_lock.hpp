#pragma once
// One server per database: an exclusive advisory lock (flock) on DB.lock beside the database,
// which holds the holder's PID and is released when the process ends, however it ends (kill -9
// leaves no stale lock). Taken by the serving process only: `sightline-server tokens` works on
// the database of a running server, as documented.
#include <memory>
#include <string>

namespace sightline::server {

class DatabaseLock {
 public:
  // Locks `db_path` + ".lock". Null with *error naming the holder's PID when another process
  // holds it, or the reason the file cannot be locked.
  static std::unique_ptr<DatabaseLock> Acquire(const std::string& db_path, std::string* error);
  ~DatabaseLock();
  DatabaseLock(const DatabaseLock&) = delete;
  DatabaseLock& operator=(const DatabaseLock&) = delete;

 private:
  explicit DatabaseLock(int fd) : fd_(fd) {}
  int fd_;
};

}  // namespace sightline::server
