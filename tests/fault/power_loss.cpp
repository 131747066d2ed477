// Power loss against the server's own storage layer (server/store), reliability plan B3.
//   fault_power_loss [--iterations N] --synchronous FULL|NORMAL [--seed S] [--frames F] [--dir D]
// (50 iterations by default, 200 with SIGHTLINE_SOAK=1.)
// Each iteration runs a child (this program, --child) that writes F frames through Store with
// group commits on the "crash" VFS (tests/fault/crash_vfs.hpp) and prints "ack SEQ" on stdout
// after each commit callback, exactly as the server acknowledges only after COMMIT. The cut point
// is drawn from [1, the I/O calls of a whole run]. The parent then opens the database with the
// normal VFS and checks: PRAGMA integrity_check is ok, the stored seqs are 1..M without a hole,
// and every acknowledged seq is stored. Exit 0 when FULL lost nothing and, with NORMAL, when at
// least one iteration lost an acknowledged commit (otherwise the VFS simulates nothing: fail).
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "server/sqlite_db.hpp"
#include "server/store.hpp"
#include "tests/fault/crash_vfs.hpp"

namespace {

using sightline::server::Db;
using sightline::server::Store;

struct Options {
  int iterations = 50;
  bool synchronous_full = true;
  uint64_t seed = 1;
  int frames = 300;
  std::string dir = "/tmp";
  // child
  bool child = false;
  std::string db;
  int64_t cut = 0;
};

void Say(const std::string& line) {
  const std::string text = line + "\n";
  if (::write(1, text.data(), text.size()) < 0) _exit(3);  // unbuffered: survives _exit
}

// The child: frames 1..F through Store on the crash VFS, acks on stdout.
int RunChild(const Options& o) {
  sightline::fault::RegisterCrashVfs({o.cut, o.seed});
  sightline::server::StoreConfig config;
  config.db.vfs = "crash";
  config.db.synchronous_full = o.synchronous_full;
  config.checkpoint_interval = std::chrono::milliseconds(20);  // checkpoints during the run too
  std::string error;
  std::unique_ptr<Store> store = Store::Open(o.db, config, &error);
  if (!store) {
    std::fprintf(stderr, "child: %s\n", error.c_str());
    return 2;
  }
  sightline::server::SessionRow row;
  row.uuid = "00000000-0000-4000-8000-000000000001";
  row.name = "power";
  if (error = store->CreateSession(&row); !error.empty()) {
    std::fprintf(stderr, "child: create session: %s\n", error.c_str());
    return 2;
  }
  std::mt19937_64 rng(o.seed * 7919 + 1);
  int seq = 1;
  while (seq <= o.frames) {
    // A burst of 1..12 items: the writer groups whatever is queued into one transaction.
    const int burst = 1 + static_cast<int>(rng() % 12);
    std::vector<std::future<std::string>> done;
    for (int i = 0; i < burst && seq <= o.frames; ++i, ++seq) {
      sightline::server::RegisteredFrame f;
      f.session_id = row.id;
      f.frame.epoch = 1;
      f.frame.seq = static_cast<uint64_t>(seq);
      f.frame.capture_time_ns = seq * 1000;
      f.frame.width = 64;
      f.frame.height = 64;
      f.frame.encoding = 1;
      f.frame.range_data.assign(8192 + rng() % 8192, static_cast<char>('a' + seq % 26));
      f.frame_index = seq - 1;
      f.pose.set_epoch(1);
      f.pose.set_seq(static_cast<uint64_t>(seq));
      f.pose.set_qw(1);
      f.tracker_state = std::string(394, '\0');
      f.reference_frame_index = 0;
      auto promise = std::make_shared<std::promise<std::string>>();
      done.push_back(promise->get_future());
      const int s = seq;
      store->Submit(std::move(f), [promise, s](const std::string& e) {
        if (e.empty()) Say("ack " + std::to_string(s));  // after COMMIT returned, as the server
        promise->set_value(e);
      });
    }
    for (auto& d : done)
      if (std::string e = d.get(); !e.empty()) {
        std::fprintf(stderr, "child: commit failed: %s\n", e.c_str());
        return 2;
      }
  }
  store.reset();
  Say("calls " + std::to_string(sightline::fault::CrashVfsCalls()));
  return 0;
}

struct ChildRun {
  int status = -1;  // exit code
  std::set<int64_t> acked;
  int64_t calls = 0;
};

ChildRun Spawn(const char* self, const Options& o, const std::string& db, int64_t cut,
               uint64_t seed) {
  int fds[2];
  if (pipe(fds) != 0) std::exit(3);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    close(fds[0]);
    close(fds[1]);
    const std::string cut_s = std::to_string(cut), seed_s = std::to_string(seed),
                      frames_s = std::to_string(o.frames);
    execl(self, self, "--child", db.c_str(), "--cut", cut_s.c_str(), "--seed", seed_s.c_str(),
          "--frames", frames_s.c_str(), "--synchronous", o.synchronous_full ? "FULL" : "NORMAL",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[1]);
  ChildRun run;
  FILE* in = fdopen(fds[0], "r");
  char line[128];
  while (std::fgets(line, sizeof line, in)) {
    long long v = 0;
    if (std::sscanf(line, "ack %lld", &v) == 1) run.acked.insert(v);
    if (std::sscanf(line, "calls %lld", &v) == 1) run.calls = v;
  }
  std::fclose(in);
  int status = 0;
  waitpid(pid, &status, 0);
  run.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return run;
}

struct Found {
  std::string integrity;
  std::vector<int64_t> seqs;
};

Found Inspect(const std::string& db_path) {
  Found found;
  std::string error;
  // Read-write with the normal VFS: the first connection recovers the WAL, as a restart would.
  std::unique_ptr<Db> db = Db::Open(db_path, /*create=*/false, /*read_only=*/false, &error);
  if (!db) {
    found.integrity = "open failed: " + error;
    return found;
  }
  auto q = db->Prepare("PRAGMA integrity_check");
  while (q.Step() == SQLITE_ROW)
    found.integrity += (found.integrity.empty() ? "" : "; ") + q.Text(0);
  auto s = db->Prepare("SELECT seq FROM frames ORDER BY seq");
  while (s.Step() == SQLITE_ROW) found.seqs.push_back(s.Int(0));
  return found;
}

int RunParent(const char* self, const Options& o) {
  const std::string sync_name = o.synchronous_full ? "FULL" : "NORMAL";
  const std::filesystem::path dir =
      std::filesystem::path(o.dir) / ("power-loss-" + sync_name + "-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  // Calibration: a whole run without a cut counts the I/O calls to draw cut points from.
  const std::string calibration_db = (dir / "calibration.db").string();
  const ChildRun whole = Spawn(self, o, calibration_db, 0, o.seed);
  if (whole.status != 0 || whole.calls == 0 || static_cast<int>(whole.acked.size()) != o.frames) {
    std::fprintf(stderr, "power-loss: the calibration run failed (exit %d, %zu acks)\n",
                 whole.status, whole.acked.size());
    return 1;
  }
  std::printf("power-loss %s: a whole run is %lld xWrite+xSync calls for %d frames\n",
              sync_name.c_str(), static_cast<long long>(whole.calls), o.frames);
  std::mt19937_64 rng(o.seed);
  int bad = 0, lossy_iterations = 0, cuts = 0;
  long long acked_total = 0, lost_total = 0, stored_total = 0;
  for (int it = 0; it < o.iterations; ++it) {
    const int64_t cut = 1 + static_cast<int64_t>(rng() % static_cast<uint64_t>(whole.calls));
    const std::string db = (dir / ("it" + std::to_string(it) + ".db")).string();
    const ChildRun run = Spawn(self, o, db, cut, rng());
    if (run.status == sightline::fault::kCrashExitCode)
      ++cuts;
    else if (run.status != 0) {
      std::fprintf(stderr, "power-loss: iteration %d: the writer exited %d\n", it, run.status);
      ++bad;
      continue;
    }
    const Found found = Inspect(db);
    const std::set<int64_t> stored(found.seqs.begin(), found.seqs.end());
    long long lost = 0;
    for (int64_t a : run.acked) lost += stored.count(a) ? 0 : 1;
    bool hole = stored.size() != found.seqs.size();  // a duplicate seq counts as a hole too
    int64_t expect = 1;
    for (int64_t s : stored) hole |= s != expect++;
    acked_total += static_cast<long long>(run.acked.size());
    stored_total += static_cast<long long>(stored.size());
    lost_total += lost;
    if (lost > 0) ++lossy_iterations;
    const bool ok_integrity = found.integrity == "ok";
    if (!ok_integrity || hole || (o.synchronous_full && lost > 0)) {
      ++bad;
      std::fprintf(stderr,
                   "power-loss %s: iteration %d (cut at call %lld): integrity '%s', %zu acked, "
                   "%zu stored, %lld acked but lost%s\n",
                   sync_name.c_str(), it, static_cast<long long>(cut), found.integrity.c_str(),
                   run.acked.size(), stored.size(), lost, hole ? ", stored seqs have a hole" : "");
    }
    std::filesystem::remove(db);
    std::filesystem::remove(db + "-wal");
    std::filesystem::remove(db + "-shm");
  }
  std::filesystem::remove_all(dir);
  std::printf(
      "power-loss %s: %d iterations, %d power cuts, %lld commits acknowledged, %lld frames "
      "found, %lld acknowledged but lost (in %d iterations), %d iterations failed a check\n",
      sync_name.c_str(), o.iterations, cuts, acked_total, stored_total, lost_total,
      lossy_iterations, bad);
  if (bad > 0) return 1;
  if (!o.synchronous_full && lossy_iterations == 0) {
    std::printf(
        "power-loss NORMAL: FAIL: no acknowledged commit was lost, so the VFS does not "
        "simulate power loss (the harness has lost its teeth)\n");
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (const char* soak = std::getenv("SIGHTLINE_SOAK"); soak && std::string(soak) == "1")
    o.iterations = 200;  // ./dev soak
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--child") {
      o.child = true;
      o.db = next();
    } else if (a == "--cut") {
      o.cut = std::atoll(next().c_str());
    } else if (a == "--seed") {
      o.seed = std::strtoull(next().c_str(), nullptr, 10);
    } else if (a == "--frames") {
      o.frames = std::atoi(next().c_str());
    } else if (a == "--iterations") {
      o.iterations = std::atoi(next().c_str());
    } else if (a == "--dir") {
      o.dir = next();
    } else if (a == "--synchronous") {
      const std::string v = next();
      if (v != "FULL" && v != "NORMAL") {
        std::fprintf(stderr, "--synchronous: FULL or NORMAL\n");
        return 2;
      }
      o.synchronous_full = v == "FULL";
    } else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  return o.child ? RunChild(o) : RunParent(argv[0], o);
}
