#pragma once
// A test-only SQLite VFS, "crash", layered over "unix", that simulates power loss (after the
// design of SQLite's own crash tests, written here from scratch): every xWrite is held in memory,
// per file path, until that file's next xSync, which applies the held writes; reads see them, as
// reads of the page cache would. At a chosen call (the N-th xWrite or xSync, counted together)
// the power is cut: each write still held is applied, dropped or trashed (its 512-byte pieces
// overwritten with random bytes, each piece by chance) at random, and the process ends with
// _exit(kCrashExitCode). Shared memory passes straight through: SQLite rebuilds it on recovery.
#include <cstdint>

namespace sightline::fault {

inline constexpr int kCrashExitCode = 77;

struct CrashVfsConfig {
  int64_t cut_at_call = 0;  // the xWrite/xSync call (1-based) that cuts the power; 0 = never
  uint64_t seed = 1;        // what happens to each held write at the cut
};

// Registers the VFS under the name "crash" (not as the default). Call once, before opening.
void RegisterCrashVfs(const CrashVfsConfig& config);
// xWrite + xSync calls so far (to choose cut points: run once without a cut, then pick).
int64_t CrashVfsCalls();

}  // namespace sightline::fault
