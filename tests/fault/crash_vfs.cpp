#include "tests/fault/crash_vfs.hpp"

#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <vector>

namespace sightline::fault {
namespace {

struct HeldWrite {
  int64_t offset = 0;
  std::string data;
};

struct State {
  std::mutex mutex;  // guards everything below
  CrashVfsConfig config;
  int64_t calls = 0;
  // Held writes per file path, in the order they were made.
  std::map<std::string, std::vector<HeldWrite>> held;
  // An open handle per path, to apply held writes of files closed since (SQLite reopens them).
  std::map<std::string, sqlite3_file*> handles;
  sqlite3_vfs* unix_vfs = nullptr;
  sqlite3_vfs vfs{};
};

State& S() {
  static State state;
  return state;
}

struct CrashFile {
  sqlite3_file base;  // must come first: SQLite sees this
  sqlite3_file* real;
  std::string* path;
};

sqlite3_file* Real(sqlite3_file* f) { return reinterpret_cast<CrashFile*>(f)->real; }
const std::string& PathOf(sqlite3_file* f) { return *reinterpret_cast<CrashFile*>(f)->path; }

int64_t RealSize(sqlite3_file* real) {
  sqlite3_int64 size = 0;
  real->pMethods->xFileSize(real, &size);
  return size;
}

// Applies the held writes of `path` through `real`. Caller holds the mutex.
void ApplyHeld(const std::string& path, sqlite3_file* real) {
  auto it = S().held.find(path);
  if (it == S().held.end()) return;
  for (const HeldWrite& w : it->second)
    real->pMethods->xWrite(real, w.data.data(), static_cast<int>(w.data.size()), w.offset);
  S().held.erase(it);
}

[[noreturn]] void CutPower() {
  // Caller holds the mutex. Every held write is applied, dropped or trashed, then the end.
  std::mt19937_64 rng(S().config.seed);
  for (auto& [path, writes] : S().held) {
    auto h = S().handles.find(path);
    if (h == S().handles.end()) continue;  // no handle left: the writes are lost
    sqlite3_file* real = h->second;
    for (HeldWrite& w : writes) {
      const int fate = static_cast<int>(rng() % 3);
      if (fate == 1) continue;  // dropped
      if (fate == 2)            // trashed, 512 bytes at a time (only bytes this write touched)
        for (size_t at = 0; at < w.data.size(); at += 512)
          if (rng() % 2)
            for (size_t i = at; i < std::min(w.data.size(), at + 512); ++i)
              w.data[i] = static_cast<char>(rng());
      real->pMethods->xWrite(real, w.data.data(), static_cast<int>(w.data.size()), w.offset);
    }
  }
  _exit(kCrashExitCode);
}

// Counts one xWrite or xSync; cuts the power when it is the chosen one. Caller holds the mutex.
void CountCall() {
  ++S().calls;
  if (S().config.cut_at_call > 0 && S().calls == S().config.cut_at_call) CutPower();
}

int Close(sqlite3_file* f) {
  std::lock_guard lock(S().mutex);
  CrashFile* file = reinterpret_cast<CrashFile*>(f);
  auto h = S().handles.find(*file->path);
  // Held writes outlive the handle (the page cache does); keep them until the path is reopened
  // or deleted. With no handle left at the cut they are lost, which is a legal outcome too.
  if (h != S().handles.end() && h->second == file->real) S().handles.erase(h);
  const int rc = file->real->pMethods->xClose(file->real);
  delete file->path;
  return rc;
}

int Read(sqlite3_file* f, void* buffer, int amount, sqlite3_int64 offset) {
  std::lock_guard lock(S().mutex);
  sqlite3_file* real = Real(f);
  std::memset(buffer, 0, static_cast<size_t>(amount));
  int rc = real->pMethods->xRead(real, buffer, amount, offset);
  if (rc != SQLITE_OK && rc != SQLITE_IOERR_SHORT_READ) return rc;
  int64_t size = RealSize(real);
  auto it = S().held.find(PathOf(f));
  if (it != S().held.end()) {
    char* out = static_cast<char*>(buffer);
    for (const HeldWrite& w : it->second) {
      const int64_t end = w.offset + static_cast<int64_t>(w.data.size());
      size = std::max(size, end);
      const int64_t lo = std::max<int64_t>(offset, w.offset);
      const int64_t hi = std::min<int64_t>(offset + amount, end);
      if (lo < hi)
        std::memcpy(out + (lo - offset), w.data.data() + (lo - w.offset),
                    static_cast<size_t>(hi - lo));
    }
  }
  return offset + amount <= size ? SQLITE_OK : SQLITE_IOERR_SHORT_READ;
}

int Write(sqlite3_file* f, const void* buffer, int amount, sqlite3_int64 offset) {
  std::lock_guard lock(S().mutex);
  CountCall();
  S().held[PathOf(f)].push_back(
      {offset, std::string(static_cast<const char*>(buffer), static_cast<size_t>(amount))});
  return SQLITE_OK;
}

int Truncate(sqlite3_file* f, sqlite3_int64 size) {
  std::lock_guard lock(S().mutex);
  // Simplification: a truncate takes effect at once, with what was held applied before it.
  ApplyHeld(PathOf(f), Real(f));
  return Real(f)->pMethods->xTruncate(Real(f), size);
}

int Sync(sqlite3_file* f, int) {
  std::lock_guard lock(S().mutex);
  CountCall();  // a cut here: the sync never completed
  ApplyHeld(PathOf(f), Real(f));
  return SQLITE_OK;  // the machine itself keeps power: no real fsync needed
}

int FileSize(sqlite3_file* f, sqlite3_int64* size) {
  std::lock_guard lock(S().mutex);
  int64_t n = RealSize(Real(f));
  auto it = S().held.find(PathOf(f));
  if (it != S().held.end())
    for (const HeldWrite& w : it->second)
      n = std::max<int64_t>(n, w.offset + static_cast<int64_t>(w.data.size()));
  *size = n;
  return SQLITE_OK;
}

int Lock(sqlite3_file* f, int level) { return Real(f)->pMethods->xLock(Real(f), level); }
int Unlock(sqlite3_file* f, int level) { return Real(f)->pMethods->xUnlock(Real(f), level); }
int CheckReservedLock(sqlite3_file* f, int* out) {
  return Real(f)->pMethods->xCheckReservedLock(Real(f), out);
}
int FileControl(sqlite3_file* f, int op, void* arg) {
  if (op == SQLITE_FCNTL_SIZE_HINT || op == SQLITE_FCNTL_MMAP_SIZE) return SQLITE_NOTFOUND;
  return Real(f)->pMethods->xFileControl(Real(f), op, arg);
}
int SectorSize(sqlite3_file* f) { return Real(f)->pMethods->xSectorSize(Real(f)); }
int DeviceCharacteristics(sqlite3_file* f) {
  return Real(f)->pMethods->xDeviceCharacteristics(Real(f));
}
int ShmMap(sqlite3_file* f, int page, int size, int extend, void volatile** out) {
  return Real(f)->pMethods->xShmMap(Real(f), page, size, extend, out);
}
int ShmLock(sqlite3_file* f, int offset, int n, int flags) {
  return Real(f)->pMethods->xShmLock(Real(f), offset, n, flags);
}
void ShmBarrier(sqlite3_file* f) { Real(f)->pMethods->xShmBarrier(Real(f)); }
int ShmUnmap(sqlite3_file* f, int delete_flag) {
  return Real(f)->pMethods->xShmUnmap(Real(f), delete_flag);
}
// No memory-mapped reads: they would bypass the held writes.
int Fetch(sqlite3_file*, sqlite3_int64, int, void** out) {
  *out = nullptr;
  return SQLITE_OK;
}
int Unfetch(sqlite3_file*, sqlite3_int64, void*) { return SQLITE_OK; }

const sqlite3_io_methods kMethods = {
    3,
    Close,
    Read,
    Write,
    Truncate,
    Sync,
    FileSize,
    Lock,
    Unlock,
    CheckReservedLock,
    FileControl,
    SectorSize,
    DeviceCharacteristics,
    ShmMap,
    ShmLock,
    ShmBarrier,
    ShmUnmap,
    Fetch,
    Unfetch,
};

int Open(sqlite3_vfs*, const char* name, sqlite3_file* f, int flags, int* out_flags) {
  CrashFile* file = reinterpret_cast<CrashFile*>(f);
  file->base.pMethods = nullptr;
  file->real = reinterpret_cast<sqlite3_file*>(reinterpret_cast<char*>(f) + sizeof(CrashFile));
  sqlite3_vfs* unix_vfs = S().unix_vfs;
  const int rc = unix_vfs->xOpen(unix_vfs, name, file->real, flags, out_flags);
  if (rc != SQLITE_OK) return rc;
  file->path =
      new std::string(name ? name : "temp:" + std::to_string(reinterpret_cast<uintptr_t>(f)));
  std::lock_guard lock(S().mutex);
  S().handles[*file->path] = file->real;
  file->base.pMethods = &kMethods;
  return SQLITE_OK;
}

int Delete(sqlite3_vfs*, const char* name, int sync_dir) {
  std::lock_guard lock(S().mutex);
  S().held.erase(name);
  return S().unix_vfs->xDelete(S().unix_vfs, name, sync_dir);
}

}  // namespace

void RegisterCrashVfs(const CrashVfsConfig& config) {
  State& s = S();
  std::lock_guard lock(s.mutex);
  s.config = config;
  s.unix_vfs = sqlite3_vfs_find("unix");
  s.vfs = *s.unix_vfs;
  s.vfs.pNext = nullptr;
  s.vfs.zName = "crash";
  s.vfs.szOsFile = static_cast<int>(sizeof(CrashFile)) + s.unix_vfs->szOsFile;
  s.vfs.xOpen = Open;
  s.vfs.xDelete = Delete;
  sqlite3_vfs_register(&s.vfs, /*makeDflt=*/0);
}

int64_t CrashVfsCalls() {
  std::lock_guard lock(S().mutex);
  return S().calls;
}

}  // namespace sightline::fault
