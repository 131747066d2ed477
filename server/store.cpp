#include "server/store.hpp"

#include <cstring>
#include <future>

#include "server/blob_pack.hpp"
#include "server/gap_repair.hpp"
#include "server/request_checks.hpp"
#include "server/schema.hpp"

namespace sightline::server {
namespace {

int64_t NowUnixNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

const char* RetentionName(v1::FrameRetention r) {
  switch (r) {
    case v1::FRAME_RETENTION_KEYFRAMES:
      return "keyframes";
    case v1::FRAME_RETENTION_NONE:
      return "none";
    default:
      return "all";
  }
}

v1::FrameRetention RetentionFromName(const std::string& s) {
  if (s == "keyframes") return v1::FRAME_RETENTION_KEYFRAMES;
  if (s == "none") return v1::FRAME_RETENTION_NONE;
  return v1::FRAME_RETENTION_ALL;
}

// How a pose lies in the poses table: this and ReadPose are the only places that know.
constexpr const char* kPoseColumns =
    "epoch, seq, capture_time_ns, tx, ty, tz, qw, qx, qy, qz, tracked, converged, keyframe, "
    "iterations, inliers, rms_residual_m, min_eigen_ratio, degenerate, icp_ms, lost, reanchored, "
    "samples, information";

v1::Pose ReadPose(const Statement& q, int first, bool with_information) {
  v1::Pose p;
  int c = first;
  p.set_epoch(static_cast<uint64_t>(q.Int(c++)));
  p.set_seq(static_cast<uint64_t>(q.Int(c++)));
  p.set_capture_time_ns(q.Int(c++));
  p.set_tx(q.Double(c++));
  p.set_ty(q.Double(c++));
  p.set_tz(q.Double(c++));
  p.set_qw(q.Double(c++));
  p.set_qx(q.Double(c++));
  p.set_qy(q.Double(c++));
  p.set_qz(q.Double(c++));
  v1::PoseHealth* h = p.mutable_health();
  h->set_tracked(q.Int(c++) != 0);
  h->set_converged(q.Int(c++) != 0);
  h->set_keyframe(q.Int(c++) != 0);
  h->set_iterations(static_cast<uint32_t>(q.Int(c++)));
  h->set_inliers(static_cast<uint32_t>(q.Int(c++)));
  h->set_rms_residual_m(q.Double(c++));
  h->set_min_eigen_ratio(q.Double(c++));
  h->set_degenerate(q.Int(c++) != 0);
  h->set_icp_ms(q.Double(c++));
  h->set_lost(q.Int(c++) != 0);
  h->set_reanchored(q.Int(c++) != 0);
  h->set_samples(static_cast<uint32_t>(q.Int(c++)));
  if (with_information)
    for (double v : UnpackVector<double>(q.Blob(c))) p.add_information(v);
  return p;
}

std::string InsertPose(Db& db, int64_t frame_id, int64_t session_id, int64_t frame_index,
                       const v1::Pose& p, const Eigen::Matrix4d& T_world_sensor) {
  Statement s = db.Prepare(
      std::string("INSERT INTO poses (frame_id, session_id, frame_index, ") + kPoseColumns +
      ", world_sensor) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  const v1::PoseHealth& h = p.health();
  const std::vector<double> information(p.information().begin(), p.information().end());
  s.Bind(1, frame_id).Bind(2, session_id).Bind(3, frame_index);
  s.Bind(4, static_cast<int64_t>(p.epoch())).Bind(5, static_cast<int64_t>(p.seq()));
  s.Bind(6, p.capture_time_ns());
  s.Bind(7, p.tx()).Bind(8, p.ty()).Bind(9, p.tz());
  s.Bind(10, p.qw()).Bind(11, p.qx()).Bind(12, p.qy()).Bind(13, p.qz());
  s.Bind(14, int64_t{h.tracked()}).Bind(15, int64_t{h.converged()}).Bind(16, int64_t{h.keyframe()});
  s.Bind(17, int64_t{h.iterations()}).Bind(18, int64_t{h.inliers()});
  s.Bind(19, h.rms_residual_m()).Bind(20, h.min_eigen_ratio()).Bind(21, int64_t{h.degenerate()});
  s.Bind(22, h.icp_ms()).Bind(23, int64_t{h.lost()}).Bind(24, int64_t{h.reanchored()});
  s.Bind(25, int64_t{h.samples()}).BindBlob(26, PackVector(information));
  s.BindBlob(
      27, std::string(reinterpret_cast<const char*>(T_world_sensor.data()), 16 * sizeof(double)));
  return s.Run();
}

std::string InsertFrame(Db& db, int64_t session_id, const FrameRecord& f,
                        std::optional<int64_t> frame_index, const char* status,
                        const std::string& reason, bool with_payload, int64_t* frame_id) {
  Statement s = db.Prepare(
      "INSERT INTO frames (session_id, epoch, seq, frame_index, capture_time_ns, status, "
      "reject_reason, width, height, crc32c, encoding, range_data, intensity_data) "
      "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?)");
  s.Bind(1, session_id).Bind(2, static_cast<int64_t>(f.epoch)).Bind(3, static_cast<int64_t>(f.seq));
  if (frame_index)
    s.Bind(4, *frame_index);
  else
    s.BindNull(4);
  s.Bind(5, f.capture_time_ns).Bind(6, std::string_view(status));
  if (reason.empty())
    s.BindNull(7);
  else
    s.Bind(7, std::string_view(reason));
  s.Bind(8, int64_t{f.width}).Bind(9, int64_t{f.height}).Bind(10, int64_t{f.crc32c});
  if (with_payload) {
    s.Bind(11, int64_t{f.encoding}).BindBlob(12, f.range_data).BindBlob(13, f.intensity_data);
  } else {
    s.BindNull(11).BindNull(12).BindNull(13);
  }
  const std::string e = s.Run();
  *frame_id = db.LastInsertRowId();
  return e;
}

// The highest seq stored (frame or gap) for a session's boot epoch; 0 when none.
int64_t StoredThrough(Db& db, int64_t session_id, uint64_t epoch) {
  Statement q = db.Prepare(
      "SELECT MAX(s) FROM (SELECT MAX(seq) AS s FROM frames WHERE session_id = ?1 AND epoch = ?2 "
      "UNION ALL SELECT MAX(to_seq) AS s FROM gaps WHERE session_id = ?1 AND epoch = ?2)");
  q.Bind(1, session_id).Bind(2, static_cast<int64_t>(epoch));
  return q.Step() == SQLITE_ROW && !q.IsNull(0) ? q.Int(0) : 0;
}

// Acknowledgements are cumulative, so a seq may only be committed right after its predecessor:
// when an earlier item's transaction failed, the later ones fail too instead of leaving a hole
// that the next ack would paper over.
std::string CheckContiguous(Db& db, int64_t session_id, uint64_t epoch, uint64_t from_seq) {
  const int64_t through = StoredThrough(db, session_id, epoch);
  if (through + 1 == static_cast<int64_t>(from_seq)) return "";
  return "seq " + std::to_string(from_seq) + " does not follow the stored " +
         std::to_string(through) + " (an earlier commit failed)";
}

std::string ApplyRegistered(Db& db, const RegisteredFrame& r) {
  int64_t frame_id = 0;
  if (std::string e = CheckContiguous(db, r.session_id, r.frame.epoch, r.frame.seq); !e.empty())
    return e;
  std::string e = InsertFrame(db, r.session_id, r.frame, r.frame_index, "registered", "",
                              /*with_payload=*/true, &frame_id);
  if (e.empty())
    e = InsertPose(db, frame_id, r.session_id, r.frame_index, r.pose, r.T_world_sensor);
  if (e.empty() && r.pose.health().keyframe())
    e = db.Prepare("INSERT INTO keyframes (frame_id, session_id, frame_index) VALUES (?,?,?)")
            .Bind(1, frame_id)
            .Bind(2, r.session_id)
            .Bind(3, r.frame_index)
            .Run();
  if (e.empty() && r.mesh) {
    const MeshPiece& m = *r.mesh;
    Statement s = db.Prepare(
        "INSERT INTO meshes (session_id, frame_id, vertex_count, triangle_count, positions, "
        "normals, triangles) VALUES (?,?,?,?,?,?,?)");
    s.Bind(1, r.session_id).Bind(2, frame_id);
    s.Bind(3, static_cast<int64_t>(m.positions.size() / 3));
    s.Bind(4, static_cast<int64_t>(m.triangles.size() / 3));
    s.BindBlob(5, PackVector(m.positions)).BindBlob(6, PackVector(m.normals));
    s.BindBlob(7, PackVector(m.triangles));
    e = s.Run();
    if (e.empty()) {
      const int64_t mesh_id = db.LastInsertRowId();
      Statement b = db.Prepare(
          "INSERT INTO mesh_bounds (id, min_x, max_x, min_y, max_y, min_z, max_z) "
          "VALUES (?,?,?,?,?,?,?)");
      b.Bind(1, mesh_id);
      for (int axis = 0; axis < 3; ++axis)
        b.Bind(2 + 2 * axis, double{m.bounds.min()[axis]})
            .Bind(3 + 2 * axis, double{m.bounds.max()[axis]});
      e = b.Run();
    }
  }
  for (int64_t index : r.strip_payload_frame_indexes) {
    if (!e.empty()) break;
    e = db.Prepare(
              "UPDATE frames SET range_data = NULL, intensity_data = NULL, encoding = NULL "
              "WHERE session_id = ? AND frame_index = ?")
            .Bind(1, r.session_id)
            .Bind(2, index)
            .Run();
  }
  if (e.empty())
    e = db.Prepare(
              "UPDATE sessions SET tracker_state = ?, reference_frame_index = ?, "
              "last_frame_index = ?, updated_unix_ns = ? WHERE id = ?")
            .BindBlob(1, r.tracker_state)
            .Bind(2, r.reference_frame_index)
            .Bind(3, r.frame_index)
            .Bind(4, NowUnixNs())
            .Bind(5, r.session_id)
            .Run();
  return e;
}

}  // namespace

std::unique_ptr<Store> Store::Open(const std::string& path, const StoreConfig& config,
                                   std::string* error) {
  std::unique_ptr<Db> db = Db::Open(path, /*create=*/true, /*read_only=*/false, error, config.db);
  if (!db) return nullptr;
  const std::string e = MigrateSchema(*db);
  if (!e.empty()) {
    *error = path + ": " + e;
    return nullptr;
  }
  return std::unique_ptr<Store>(new Store(path, config, std::move(db)));
}

Store::Store(std::string path, StoreConfig config, std::unique_ptr<Db> writer)
    : path_(std::move(path)), config_(config), writer_(std::move(writer)) {
  writer_thread_ = std::thread([this] { WriterLoop(); });
}

Store::~Store() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  writer_thread_.join();
  writer_->Exec("PRAGMA wal_checkpoint(TRUNCATE)");
}

uint64_t Store::commits() const {
  std::lock_guard lock(mutex_);
  return commits_;
}

uint64_t Store::failed_commits() const {
  std::lock_guard lock(mutex_);
  return failed_commits_;
}

void Store::Enqueue(Job job) {
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(std::move(job));
  }
  wake_.notify_one();
}

void Store::WriterLoop() {
  auto last_checkpoint = std::chrono::steady_clock::now();
  for (;;) {
    std::vector<Job> group;
    {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, config_.checkpoint_interval,
                     [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty() && stopping_) return;
      // Group commit: everything queued so far, up to max_group, shares one fsync.
      while (!queue_.empty() && static_cast<int>(group.size()) < config_.max_group) {
        group.push_back(std::move(queue_.front()));
        queue_.pop_front();
      }
    }
    if (!group.empty()) {
      std::string error;
      const auto begin = std::chrono::steady_clock::now();
      {
        Transaction tx(*writer_);
        error = tx.error();
        for (size_t i = 0; error.empty() && i < group.size(); ++i) error = group[i].apply(*writer_);
        if (error.empty()) error = tx.Commit();
      }
      commit_latency_.Record(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count());
      if (error.empty()) {
        {
          std::lock_guard lock(mutex_);
          ++commits_;
        }
        for (Job& job : group) job.done("");
      } else {
        {
          std::lock_guard lock(mutex_);
          ++failed_commits_;
        }
        // One bad item must not fail the others: retry each in a transaction of its own.
        for (Job& job : group) {
          Transaction tx(*writer_);
          std::string e = tx.error();
          if (e.empty()) e = job.apply(*writer_);
          if (e.empty()) e = tx.Commit();
          job.done(e);
        }
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - last_checkpoint >= config_.checkpoint_interval) {
      writer_->Exec("PRAGMA wal_checkpoint(PASSIVE)");
      last_checkpoint = now;
    }
  }
}

std::string Store::RunSync(std::function<std::string(Db&)> apply) {
  auto result = std::make_shared<std::promise<std::string>>();
  std::future<std::string> future = result->get_future();
  Enqueue({std::move(apply), [result](const std::string& e) { result->set_value(e); }});
  return future.get();
}

void Store::Submit(SurfaceRecord item, Done done) {
  Enqueue({[item = std::move(item)](Db& db) { return ApplySurface(db, item); }, std::move(done)});
}

std::string Store::LoadSurface(int64_t session_id, const std::optional<Eigen::AlignedBox3f>& box,
                               std::vector<core::SurfacePiece>* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  return LoadSurfacePieces(*db, session_id, box, out);
}

void Store::Submit(RegisteredFrame item, Done done) {
  Enqueue(
      {[item = std::move(item)](Db& db) { return ApplyRegistered(db, item); }, std::move(done)});
}

void Store::Submit(RejectedFrame item, Done done) {
  Enqueue({[item = std::move(item)](Db& db) {
             int64_t id = 0;
             if (std::string e =
                     CheckContiguous(db, item.session_id, item.frame.epoch, item.frame.seq);
                 !e.empty())
               return e;
             return InsertFrame(db, item.session_id, item.frame, std::nullopt, "rejected",
                                item.reason, /*with_payload=*/false, &id);
           },
           std::move(done)});
}

void Store::Submit(MapSnapshotRecord item, Done done) {
  Enqueue({[item = std::move(item)](Db& db) {
             // Queued after the commit of its last frame: when that failed, the snapshot holds
             // a frame the database does not, and must not be kept.
             Statement q =
                 db.Prepare("SELECT COALESCE(last_frame_index, -1) FROM sessions WHERE id = ?");
             q.Bind(1, item.session_id);
             if (q.Step() != SQLITE_ROW) return std::string("no such session");
             if (q.Int(0) < item.frames - 1)
               return "its frames up to " + std::to_string(item.frames - 1) +
                      " are not all stored (the last is " + std::to_string(q.Int(0)) + ")";
             return db
                 .Prepare(
                     "INSERT OR REPLACE INTO map_snapshots (session_id, frames, recorded_unix_ns, "
                     "data) VALUES (?,?,?,?)")
                 .Bind(1, item.session_id)
                 .Bind(2, item.frames)
                 .Bind(3, NowUnixNs())
                 .BindBlob(4, item.data)
                 .Run();
           },
           std::move(done)});
}

void Store::Submit(GapRecord item, Done done) {
  Enqueue({[item](Db& db) {
             if (std::string e = CheckContiguous(db, item.session_id, item.epoch, item.from_seq);
                 !e.empty())
               return e;
             return db
                 .Prepare(
                     "INSERT INTO gaps (session_id, epoch, from_seq, to_seq, declared_by, "
                     "recorded_unix_ns) VALUES (?,?,?,?,?,?)")
                 .Bind(1, item.session_id)
                 .Bind(2, static_cast<int64_t>(item.epoch))
                 .Bind(3, static_cast<int64_t>(item.from_seq))
                 .Bind(4, static_cast<int64_t>(item.to_seq))
                 .Bind(5, std::string_view(item.declared_by_agent ? "agent" : "server"))
                 .Bind(6, NowUnixNs())
                 .Run();
           },
           std::move(done)});
}

void Store::AfterCommitted(Done done) {
  Enqueue({[](Db&) { return std::string(); }, std::move(done)});
}

std::string Store::CreateSession(SessionRow* row) {
  return RunSync([row](Db& db) {
    Statement s = db.Prepare(
        "INSERT INTO sessions (uuid, name, state, created_unix_ns, updated_unix_ns, retention, "
        "sensor, sensor_text, tracker, tracker_text, tenant, owner) VALUES "
        "(?,?,?,?,?,?,?,?,?,?,?,?)");
    s.Bind(1, std::string_view(row->uuid)).Bind(2, std::string_view(row->name));
    s.Bind(3, std::string_view(row->open ? "open" : "closed"));
    s.Bind(4, row->created_unix_ns).Bind(5, row->updated_unix_ns);
    s.Bind(6, std::string_view(RetentionName(row->retention)));
    s.BindBlob(7, row->sensor.SerializeAsString()).Bind(8, row->sensor.DebugString());
    s.BindBlob(9, row->tracker.SerializeAsString()).Bind(10, row->tracker.DebugString());
    s.Bind(11, std::string_view(row->tenant)).Bind(12, std::string_view(row->owner));
    const std::string e = s.Run();
    row->id = db.LastInsertRowId();
    return e;
  });
}

std::string Store::CloseSession(int64_t session_id, int64_t now_unix_ns) {
  return RunSync([=](Db& db) {
    return db.Prepare("UPDATE sessions SET state = 'closed', updated_unix_ns = ? WHERE id = ?")
        .Bind(1, now_unix_ns)
        .Bind(2, session_id)
        .Run();
  });
}

std::string Store::DeleteSession(int64_t session_id, int64_t* bytes_freed) {
  return RunSync([session_id, bytes_freed](Db& db) -> std::string {
    if (std::string e = MeasureSessionBytes(db, session_id, bytes_freed); !e.empty()) return e;
    // Children before parents (foreign keys): bounds and meshes, then what refers to frames.
    static constexpr const char* kDeletes[] = {
        "DELETE FROM mesh_bounds WHERE id IN (SELECT id FROM meshes WHERE session_id = ?)",
        "DELETE FROM meshes WHERE session_id = ?",
        "DELETE FROM keyframes WHERE session_id = ?",
        "DELETE FROM poses WHERE session_id = ?",
        "DELETE FROM gaps WHERE session_id = ?",
        "DELETE FROM map_snapshots WHERE session_id = ?",
        "DELETE FROM frames WHERE session_id = ?",
        "DELETE FROM sessions WHERE id = ?",
    };
    if (std::string e = DeleteSurface(db, session_id); !e.empty()) return e;
    for (const char* sql : kDeletes)
      if (std::string e = db.Prepare(sql).Bind(1, session_id).Run(); !e.empty()) return e;
    return "";
  });
}

std::string Store::LoadTenantUsage(const std::string& tenant, TenantUsage* usage,
                                   std::optional<TenantQuota>* quota) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  if (error = MeasureTenantUsage(*db, tenant, usage); !error.empty()) return error;
  return LoadTenantQuota(*db, tenant, quota);
}

std::unique_ptr<Db> Store::Reader(std::string* error) const {
  std::unique_ptr<Db> db = Db::Open(path_, /*create=*/false, /*read_only=*/true, error, config_.db);
  if (db) db->SetDeadline(std::chrono::steady_clock::now() + config_.query_budget);
  return db;
}

std::string Store::LoadSessions(std::vector<SessionRow>* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  Statement q = db->Prepare(
      "SELECT id, uuid, name, state, created_unix_ns, updated_unix_ns, retention, sensor, "
      "tracker, tracker_state, reference_frame_index, last_frame_index, tenant, owner FROM "
      "sessions "
      "ORDER BY id");
  out->clear();
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) {
    SessionRow r;
    r.id = q.Int(0);
    r.uuid = q.Text(1);
    r.name = q.Text(2);
    r.open = q.Text(3) == "open";
    r.created_unix_ns = q.Int(4);
    r.updated_unix_ns = q.Int(5);
    r.retention = RetentionFromName(q.Text(6));
    if (!r.sensor.ParseFromString(q.Blob(7)) || !r.tracker.ParseFromString(q.Blob(8)))
      return "session '" + r.name + "': stored sensor or tracker parameters do not parse";
    r.tracker_state = q.Blob(9);
    r.reference_frame_index = q.IsNull(10) ? -1 : q.Int(10);
    r.last_frame_index = q.IsNull(11) ? -1 : q.Int(11);
    r.tenant = q.Text(12);
    r.owner = q.Text(13);
    out->push_back(std::move(r));
  }
  return rc == SQLITE_DONE ? "" : db->LastError();
}

std::string Store::LoadResumeState(int64_t session_id, SessionRow* row) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  Statement q = db->Prepare(
      "SELECT tracker_state, reference_frame_index, last_frame_index FROM sessions WHERE id = ?");
  q.Bind(1, session_id);
  if (q.Step() != SQLITE_ROW) return "session " + std::to_string(session_id) + " is not stored";
  row->tracker_state = q.Blob(0);
  row->reference_frame_index = q.IsNull(1) ? -1 : q.Int(1);
  row->last_frame_index = q.IsNull(2) ? -1 : q.Int(2);
  return "";
}

std::string Store::CheckInvariants(int64_t session_id, std::string* problem) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  problem->clear();
  // Each query yields one text row describing the first violation it finds, or none.
  static constexpr const char* kChecks[] = {
      "SELECT 'frame epoch ' || epoch || ' seq ' || seq || ' is outside 1..' || ?2 FROM frames "
      "WHERE session_id = ?1 AND (seq < 1 OR seq > ?2 OR epoch < 1) LIMIT 1",
      "SELECT 'pose epoch ' || epoch || ' seq ' || seq || ' is outside 1..' || ?2 FROM poses "
      "WHERE session_id = ?1 AND (seq < 1 OR seq > ?2 OR epoch < 1) LIMIT 1",
      "SELECT 'gap epoch ' || epoch || ' ' || from_seq || '..' || to_seq || ' is outside 1..' || "
      "?2 || ' or ends before it starts' FROM gaps WHERE session_id = ?1 AND (from_seq < 1 OR "
      "to_seq > ?2 OR to_seq < from_seq OR epoch < 1) LIMIT 1",
      "SELECT 'gaps ' || a.from_seq || '..' || a.to_seq || ' and ' || b.from_seq || '..' || "
      "b.to_seq || ' of epoch ' || a.epoch || ' overlap' FROM gaps a JOIN gaps b ON "
      "a.session_id = b.session_id AND a.epoch = b.epoch AND a.rowid < b.rowid AND "
      "a.from_seq <= b.to_seq AND b.from_seq <= a.to_seq WHERE a.session_id = ?1 LIMIT 1",
      "SELECT 'gap epoch ' || g.epoch || ' ' || g.from_seq || '..' || g.to_seq || "
      "' covers stored seq ' || f.seq FROM gaps g JOIN frames f ON f.session_id = g.session_id "
      "AND f.epoch = g.epoch AND f.seq BETWEEN g.from_seq AND g.to_seq WHERE g.session_id = ?1 "
      "LIMIT 1",
  };
  for (const char* sql : kChecks) {
    Statement q = db->Prepare(sql);
    q.Bind(1, session_id).Bind(2, static_cast<int64_t>(kMaxSeq));
    const int rc = q.Step();
    if (rc == SQLITE_ROW) {
      *problem = q.Text(0);
      return "";
    }
    if (rc != SQLITE_DONE) return db->LastError();
  }
  return "";
}

std::string Store::RepairGaps(int64_t session_id, std::vector<std::string>* repairs) {
  return RunSync([session_id, repairs](Db& db) -> std::string {
    Statement keys = db.Prepare(
        "SELECT 1 FROM frames WHERE session_id = ?1 AND (seq < 1 OR seq > ?2 OR epoch < 1) UNION "
        "ALL SELECT 1 FROM poses WHERE session_id = ?1 AND (seq < 1 OR seq > ?2 OR epoch < 1) "
        "LIMIT 1");
    keys.Bind(1, session_id).Bind(2, static_cast<int64_t>(kMaxSeq));
    if (int rc = keys.Step(); rc == SQLITE_ROW)
      return "";  // frames to quarantine, not repair
    else if (rc != SQLITE_DONE)
      return db.LastError();
    std::map<int64_t, std::vector<SeqRange>> by_epoch;
    Statement gaps =
        db.Prepare("SELECT epoch, from_seq, to_seq FROM gaps WHERE session_id = ? ORDER BY id");
    gaps.Bind(1, session_id);
    int rc;
    while ((rc = gaps.Step()) == SQLITE_ROW)
      by_epoch[gaps.Int(0)].push_back({gaps.Int(1), gaps.Int(2)});
    if (rc != SQLITE_DONE) return db.LastError();
    for (const auto& [epoch, stored] : by_epoch) {
      std::vector<int64_t> seqs;
      Statement frames =
          db.Prepare("SELECT seq FROM frames WHERE session_id = ? AND epoch = ? ORDER BY seq");
      frames.Bind(1, session_id).Bind(2, epoch);
      while ((rc = frames.Step()) == SQLITE_ROW) seqs.push_back(frames.Int(0));
      if (rc != SQLITE_DONE) return db.LastError();
      std::vector<SeqRange> sorted = stored;
      std::sort(sorted.begin(), sorted.end(),
                [](const SeqRange& a, const SeqRange& b) { return a.from < b.from; });
      const std::vector<SeqRange> repaired =
          server::RepairGaps(stored, seqs, static_cast<int64_t>(kMaxSeq));
      if (repaired == sorted) continue;
      auto text = [](const std::vector<SeqRange>& ranges) {
        std::string out;
        for (const SeqRange& r : ranges)
          out += (out.empty() ? "" : ", ") + std::to_string(r.from) + ".." + std::to_string(r.to);
        return out.empty() ? std::string("none") : out;
      };
      Statement drop = db.Prepare("DELETE FROM gaps WHERE session_id = ? AND epoch = ?");
      if (std::string e = drop.Bind(1, session_id).Bind(2, epoch).Run(); !e.empty()) return e;
      for (const SeqRange& r : repaired) {
        Statement add = db.Prepare(
            "INSERT INTO gaps (session_id, epoch, from_seq, to_seq, declared_by, "
            "recorded_unix_ns) VALUES (?, ?, ?, ?, 'server', ?)");
        add.Bind(1, session_id).Bind(2, epoch).Bind(3, r.from).Bind(4, r.to).Bind(5, NowUnixNs());
        if (std::string e = add.Run(); !e.empty()) return e;
      }
      repairs->push_back("epoch " + std::to_string(epoch) + " gaps " + text(sorted) + " became " +
                         text(repaired));
    }
    return "";
  });
}

std::string Store::LoadCounts(int64_t session_id, SessionCounts* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  *out = {};
  Statement q = db->Prepare(
      "SELECT COALESCE(SUM(tracked), 0), COALESCE(SUM(1 - tracked), 0), COALESCE(SUM(keyframe), "
      "0), "
      "COALESCE(MIN(capture_time_ns), 0), COALESCE(MAX(capture_time_ns), 0), "
      "COALESCE(MAX(frame_index) + 1, 0), COALESCE(SUM(lost), 0), COALESCE(SUM(reanchored), 0) "
      "FROM poses WHERE session_id = ?");
  q.Bind(1, session_id);
  if (q.Step() != SQLITE_ROW) return db->LastError();
  out->frames_registered = static_cast<uint64_t>(q.Int(0));
  out->frames_failed = static_cast<uint64_t>(q.Int(1));
  out->keyframes = static_cast<uint64_t>(q.Int(2));
  out->first_capture_time_ns = q.Int(3);
  out->last_capture_time_ns = q.Int(4);
  out->next_frame_index = q.Int(5);
  out->frames_lost = static_cast<uint64_t>(q.Int(6));
  out->frames_reanchored = static_cast<uint64_t>(q.Int(7));
  Statement r =
      db->Prepare("SELECT COUNT(*) FROM frames WHERE session_id = ? AND status = 'rejected'");
  r.Bind(1, session_id);
  if (r.Step() != SQLITE_ROW) return db->LastError();
  out->frames_rejected = static_cast<uint64_t>(r.Int(0));
  Statement m = db->Prepare(
      "SELECT COUNT(*), COALESCE(SUM(triangle_count), 0) FROM meshes WHERE session_id = ?");
  m.Bind(1, session_id);
  if (m.Step() != SQLITE_ROW) return db->LastError();
  out->mesh_pieces = static_cast<uint64_t>(m.Int(0));
  out->mesh_triangles = static_cast<uint64_t>(m.Int(1));
  // committed_through per epoch: the highest seq in frames or gaps.
  Statement c = db->Prepare(
      "SELECT epoch, MAX(s) FROM (SELECT epoch, seq AS s FROM frames WHERE session_id = ?1 "
      "UNION ALL SELECT epoch, to_seq AS s FROM gaps WHERE session_id = ?1) GROUP BY epoch");
  c.Bind(1, session_id);
  int rc;
  while ((rc = c.Step()) == SQLITE_ROW)
    out->committed_through[static_cast<uint64_t>(c.Int(0))] = static_cast<uint64_t>(c.Int(1));
  if (rc != SQLITE_DONE) return db->LastError();
  // TOTAL sums in floating point: gaps an older server stored unchecked may add up past int64
  // (SUM then fails with "integer overflow" and the session would not load).
  Statement g = db->Prepare("SELECT TOTAL(to_seq - from_seq + 1) FROM gaps WHERE session_id = ?");
  g.Bind(1, session_id);
  if (g.Step() != SQLITE_ROW) return db->LastError();
  const double gapped = g.Double(0);
  out->frames_gapped = gapped >= 0x1p64 ? UINT64_MAX
                       : gapped > 0     ? static_cast<uint64_t>(gapped)
                                        : 0;
  return "";
}

namespace {
FrameRecord ReadFrame(const Statement& q) {
  FrameRecord f;
  f.epoch = static_cast<uint64_t>(q.Int(0));
  f.seq = static_cast<uint64_t>(q.Int(1));
  f.capture_time_ns = q.Int(2);
  f.width = static_cast<uint32_t>(q.Int(3));
  f.height = static_cast<uint32_t>(q.Int(4));
  f.crc32c = static_cast<uint32_t>(q.Int(5));
  f.encoding = q.IsNull(6) ? 0 : static_cast<int>(q.Int(6));
  f.range_data = q.Blob(7);
  f.intensity_data = q.Blob(8);
  return f;
}
constexpr const char* kFrameColumns =
    "epoch, seq, capture_time_ns, width, height, crc32c, encoding, range_data, intensity_data";
}  // namespace

std::string Store::LoadFrame(int64_t session_id, int64_t frame_index, FrameRecord* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  Statement q = db->Prepare(std::string("SELECT ") + kFrameColumns +
                            " FROM frames WHERE session_id = ? AND frame_index = ?");
  q.Bind(1, session_id).Bind(2, frame_index);
  const int rc = q.Step();
  if (rc == SQLITE_DONE) return "frame " + std::to_string(frame_index) + " is not stored";
  if (rc != SQLITE_ROW) return db->LastError();
  if (q.IsNull(6)) return "frame " + std::to_string(frame_index) + " has no stored payload";
  *out = ReadFrame(q);
  return "";
}

std::string Store::LoadTrackedFrame(int64_t session_id, int64_t frame_index,
                                    TrackedRecord* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  // The pose's columns come from a subquery that names only them, so kFrameColumns stay
  // unambiguous (frames and poses share epoch, seq and capture_time_ns).
  Statement q = db->Prepare(std::string("SELECT ") + kFrameColumns +
                            ", p.world_sensor, p.tracked, p.keyframe FROM frames JOIN (SELECT "
                            "frame_id, world_sensor, tracked, keyframe FROM poses) p ON "
                            "p.frame_id = frames.id WHERE session_id = ? AND frame_index = ?");
  q.Bind(1, session_id).Bind(2, frame_index);
  const int rc = q.Step();
  const std::string name = "frame " + std::to_string(frame_index);
  if (rc == SQLITE_DONE) return name + " is not stored";
  if (rc != SQLITE_ROW) return db->LastError();
  if (q.IsNull(6)) return name + " has no stored payload";
  const std::string matrix = q.IsNull(9) ? std::string() : q.Blob(9);
  if (matrix.size() != 16 * sizeof(double)) return name + " has no exact pose stored";
  out->frame = ReadFrame(q);
  std::memcpy(out->T_world_sensor.data(), matrix.data(), matrix.size());
  out->tracked = q.Int(10) != 0;
  out->keyframe = q.Int(11) != 0;
  return "";
}

std::string Store::LoadKeyframeIndexes(int64_t session_id, std::vector<int64_t>* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  Statement q = db->Prepare(
      "SELECT frame_index FROM poses WHERE session_id = ? AND keyframe = 1 ORDER BY frame_index");
  q.Bind(1, session_id);
  out->clear();
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) out->push_back(q.Int(0));
  return rc == SQLITE_DONE ? "" : db->LastError();
}

std::string Store::LoadMapSnapshot(int64_t session_id, MapSnapshotRecord* out) const {
  *out = MapSnapshotRecord{};
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  Statement q = db->Prepare("SELECT frames, data FROM map_snapshots WHERE session_id = ?");
  q.Bind(1, session_id);
  const int rc = q.Step();
  if (rc == SQLITE_DONE) return "";
  if (rc != SQLITE_ROW) return db->LastError();
  out->session_id = session_id;
  out->frames = q.Int(0);
  out->data = q.Blob(1);
  return "";
}

std::string Store::FindFrame(int64_t session_id, uint64_t epoch, uint64_t seq,
                             std::optional<FrameRecord>* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  Statement q = db->Prepare(std::string("SELECT ") + kFrameColumns +
                            " FROM frames WHERE session_id = ? AND epoch = ? AND seq = ?");
  q.Bind(1, session_id).Bind(2, static_cast<int64_t>(epoch)).Bind(3, static_cast<int64_t>(seq));
  const int rc = q.Step();
  out->reset();
  if (rc == SQLITE_ROW) *out = ReadFrame(q);
  return rc == SQLITE_ROW || rc == SQLITE_DONE ? "" : db->LastError();
}

std::string Store::LoadPose(int64_t session_id, uint64_t epoch, uint64_t seq,
                            std::optional<v1::Pose>* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  Statement q = db->Prepare(std::string("SELECT ") + kPoseColumns +
                            " FROM poses WHERE session_id = ? AND epoch = ? AND seq = ?");
  q.Bind(1, session_id).Bind(2, static_cast<int64_t>(epoch)).Bind(3, static_cast<int64_t>(seq));
  const int rc = q.Step();
  out->reset();
  if (rc == SQLITE_ROW) *out = ReadPose(q, 0, /*with_information=*/false);
  return rc == SQLITE_ROW || rc == SQLITE_DONE ? "" : db->LastError();
}

std::string Store::LoadTrajectory(int64_t session_id, int64_t start_ns, int64_t end_ns,
                                  bool with_information, std::vector<v1::Pose>* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  Statement q = db->Prepare(std::string("SELECT ") + kPoseColumns +
                            " FROM poses WHERE session_id = ? AND capture_time_ns >= ? AND "
                            "capture_time_ns <= ? ORDER BY frame_index");
  q.Bind(1, session_id).Bind(2, start_ns).Bind(3, end_ns);
  out->clear();
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) out->push_back(ReadPose(q, 0, with_information));
  return rc == SQLITE_DONE ? "" : db->LastError();
}

std::string Store::LoadPosesAround(int64_t session_id, int64_t t_ns,
                                   std::optional<v1::Pose>* before,
                                   std::optional<v1::Pose>* after) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  const auto one = [&](const char* where_order, std::optional<v1::Pose>* out) -> std::string {
    Statement q = db->Prepare(std::string("SELECT ") + kPoseColumns +
                              " FROM poses WHERE session_id = ? AND " + where_order + " LIMIT 1");
    q.Bind(1, session_id).Bind(2, t_ns);
    const int rc = q.Step();
    out->reset();
    if (rc == SQLITE_ROW) *out = ReadPose(q, 0, false);
    return rc == SQLITE_ROW || rc == SQLITE_DONE ? "" : db->LastError();
  };
  std::string e =
      one("capture_time_ns <= ? ORDER BY capture_time_ns DESC, frame_index DESC", before);
  if (e.empty())
    e = one("capture_time_ns >= ? ORDER BY capture_time_ns ASC, frame_index ASC", after);
  return e;
}

std::string Store::LoadMeshes(int64_t session_id, const std::optional<Eigen::AlignedBox3f>& box,
                              std::vector<MeshPiece>* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  // With a box, mesh_bounds goes first (CROSS JOIN fixes the order) so the R*Tree does the
  // search; without one, the session's index on meshes does.
  std::string sql =
      "SELECT m.positions, m.normals, m.triangles, b.min_x, b.max_x, b.min_y, b.max_y, b.min_z, "
      "b.max_z FROM ";
  sql += box ? "mesh_bounds b CROSS JOIN meshes m ON m.id = b.id"
             : "meshes m JOIN mesh_bounds b ON b.id = m.id";
  sql += " WHERE m.session_id = ?";
  if (box)
    sql +=
        " AND b.max_x >= ? AND b.min_x <= ? AND b.max_y >= ? AND b.min_y <= ? AND "
        "b.max_z >= ? AND b.min_z <= ?";
  sql += " ORDER BY m.id";
  Statement q = db->Prepare(sql);
  q.Bind(1, session_id);
  if (box)
    for (int axis = 0; axis < 3; ++axis)
      q.Bind(2 + 2 * axis, double{box->min()[axis]}).Bind(3 + 2 * axis, double{box->max()[axis]});
  out->clear();
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) {
    MeshPiece m;
    m.positions = UnpackVector<float>(q.Blob(0));
    m.normals = UnpackVector<float>(q.Blob(1));
    m.triangles = UnpackVector<uint32_t>(q.Blob(2));
    m.bounds = Eigen::AlignedBox3f(
        Eigen::Vector3f(float(q.Double(3)), float(q.Double(5)), float(q.Double(7))),
        Eigen::Vector3f(float(q.Double(4)), float(q.Double(6)), float(q.Double(8))));
    out->push_back(std::move(m));
  }
  if (rc == SQLITE_INTERRUPT) return "the query took longer than its budget";
  return rc == SQLITE_DONE ? "" : db->LastError();
}

std::string Store::LoadIcpTimes(int64_t session_id, int limit, std::vector<double>* out) const {
  std::string error;
  std::unique_ptr<Db> db = Reader(&error);
  if (!db) return error;
  Statement q = db->Prepare(
      "SELECT icp_ms FROM (SELECT icp_ms, frame_index FROM poses WHERE session_id = ? "
      "ORDER BY frame_index DESC LIMIT ?) ORDER BY frame_index");
  q.Bind(1, session_id).Bind(2, int64_t{limit});
  out->clear();
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) out->push_back(q.Double(0));
  return rc == SQLITE_DONE ? "" : db->LastError();
}

}  // namespace sightline::server
