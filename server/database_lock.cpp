#include "server/database_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace sightline::server {

std::unique_ptr<DatabaseLock> DatabaseLock::Acquire(const std::string& db_path,
                                                    std::string* error) {
  const std::string path = db_path + ".lock";
  const int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0) {
    *error = path + ": cannot open the lock file: " + std::strerror(errno);
    return nullptr;
  }
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int lock_errno = errno;
    char holder[32] = {0};
    const ssize_t n = pread(fd, holder, sizeof holder - 1, 0);
    close(fd);
    if (lock_errno != EWOULDBLOCK) {
      *error = path + ": cannot lock: " + std::strerror(lock_errno);
      return nullptr;
    }
    std::string pid(holder, n > 0 ? static_cast<size_t>(n) : 0);
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    *error = db_path + " is in use by another sightline-server (PID " +
             (pid.empty() ? std::string("unknown") : pid) + ", holding " + path +
             "): one server per database; stop that one or give another --db";
    return nullptr;
  }
  const std::string pid = std::to_string(getpid()) + "\n";
  if (ftruncate(fd, 0) != 0 ||
      pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    *error = path + ": cannot write the PID: " + std::strerror(errno);
    close(fd);
    return nullptr;
  }
  return std::unique_ptr<DatabaseLock>(new DatabaseLock(fd));
}

DatabaseLock::~DatabaseLock() { close(fd_); }

}  // namespace sightline::server
