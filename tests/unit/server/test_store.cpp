// The SQLite store on real database files: schema and migrations, commits in sequence, the
// contiguity rule, and reads (trajectory, poses around t, meshes in a box through the R*Tree).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <future>

#include "server/schema.hpp"
#include "server/sqlite_db.hpp"
#include "server/store.hpp"

namespace sightline::server {
namespace {

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char folder[] = "/tmp/sightline-store-XXXXXX";
    dir_ = mkdtemp(folder);
    path_ = dir_ + "/store.db";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::unique_ptr<Store> Open() {
    std::string error;
    auto store = Store::Open(path_, StoreConfig{}, &error);
    EXPECT_TRUE(store) << error;
    return store;
  }

  static int64_t CreateSession(Store& store, const std::string& name) {
    SessionRow row;
    row.uuid = "uuid-" + name;
    row.name = name;
    row.sensor.set_name("test");
    EXPECT_EQ(store.CreateSession(&row), "");
    return row.id;
  }

  // Submits and waits for the commit; returns its error ("" = committed).
  template <typename Item>
  static std::string Commit(Store& store, Item item) {
    std::promise<std::string> done;
    store.Submit(std::move(item), [&](const std::string& e) { done.set_value(e); });
    return done.get_future().get();
  }

  static RegisteredFrame Frame(int64_t session, uint64_t seq, int64_t t_ns, double x) {
    RegisteredFrame r;
    r.session_id = session;
    r.frame.epoch = 1;
    r.frame.seq = seq;
    r.frame.capture_time_ns = t_ns;
    r.frame.width = r.frame.height = 2;
    r.frame.encoding = 1;
    r.frame.range_data = std::string(16, 'r');
    r.frame_index = static_cast<int64_t>(seq) - 1;
    r.pose.set_epoch(1);
    r.pose.set_seq(seq);
    r.pose.set_capture_time_ns(t_ns);
    r.pose.set_tx(x);
    r.pose.set_qw(1);
    for (int i = 0; i < 36; ++i) r.pose.add_information(i);
    r.tracker_state = "state";
    return r;
  }

  std::string dir_;
  std::string path_;
};

TEST_F(StoreTest, CreatesTheSchemaOnceAndRefusesANewerOne) {
  { auto store = Open(); }
  { auto store = Open(); }  // reopening migrates nothing and keeps the data
  std::string error;
  auto db = Db::Open(path_, false, false, &error);
  ASSERT_TRUE(db) << error;
  Statement q =
      db->Prepare("SELECT version, (SELECT COUNT(*) FROM schema_version) FROM schema_version");
  ASSERT_EQ(q.Step(), SQLITE_ROW);
  EXPECT_EQ(q.Int(0), kSchemaVersion);
  EXPECT_EQ(q.Int(1), 1);
  ASSERT_EQ(db->Exec("UPDATE schema_version SET version = 99"), "");
  db.reset();
  auto refused = Store::Open(path_, StoreConfig{}, &error);
  EXPECT_FALSE(refused);
  EXPECT_NE(error.find("newer than this server"), std::string::npos) << error;
}

TEST_F(StoreTest, CommitsInSequenceAndRefusesAHoleUnderTheAck) {
  auto store = Open();
  const int64_t s = CreateSession(*store, "a");
  EXPECT_EQ(Commit(*store, Frame(s, 1, 100, 0.0)), "");
  EXPECT_EQ(Commit(*store, Frame(s, 2, 200, 0.1)), "");
  // Seq 4 without 3: a cumulative ack for 4 would cover a frame that is not stored.
  EXPECT_NE(Commit(*store, Frame(s, 4, 400, 0.3)), "");
  // A declared gap makes the hole explicit; then 4 follows it.
  EXPECT_EQ(Commit(*store, GapRecord{s, 1, 3, 3, true}), "");
  EXPECT_EQ(Commit(*store, Frame(s, 4, 400, 0.3)), "");
  // The same seq twice is refused.
  EXPECT_NE(Commit(*store, Frame(s, 4, 400, 0.3)), "");
  SessionCounts counts;
  ASSERT_EQ(store->LoadCounts(s, &counts), "");
  EXPECT_EQ(counts.committed_through.at(1), 4u);
  EXPECT_EQ(counts.frames_gapped, 1u);
  EXPECT_EQ(counts.frames_registered, 0u);  // health.tracked is false in these poses
  EXPECT_EQ(counts.frames_failed, 3u);
}

// One map snapshot per session, the newest replacing the last, and only over stored frames: one
// queued after a frame whose commit failed is refused.
TEST_F(StoreTest, KeepsTheNewestMapSnapshotOfStoredFramesOnly) {
  auto store = Open();
  const int64_t s = CreateSession(*store, "a");
  MapSnapshotRecord got;
  EXPECT_EQ(store->LoadMapSnapshot(s, &got), "");
  EXPECT_EQ(got.frames, 0) << "none yet";
  EXPECT_EQ(Commit(*store, MapSnapshotRecord{s, 1, "early"}),
            "its frames up to 0 are not all stored (the last is -1)");
  for (uint64_t seq = 1; seq <= 3; ++seq) ASSERT_EQ(Commit(*store, Frame(s, seq, 100, 0)), "");
  EXPECT_EQ(Commit(*store, MapSnapshotRecord{s, 2, "two"}), "");
  EXPECT_EQ(Commit(*store, MapSnapshotRecord{s, 3, std::string("three\0", 6)}), "");
  EXPECT_NE(Commit(*store, MapSnapshotRecord{s, 4, "four"}), "");
  ASSERT_EQ(store->LoadMapSnapshot(s, &got), "");
  EXPECT_EQ(got.frames, 3);
  EXPECT_EQ(got.data, std::string("three\0", 6));
  EXPECT_NE(Commit(*store, MapSnapshotRecord{s + 1, 1, "x"}), "") << "no such session";
}

TEST_F(StoreTest, ReadsTrajectoriesPosesAroundATimeAndTheInformationMatrix) {
  auto store = Open();
  const int64_t s = CreateSession(*store, "a");
  const int64_t other = CreateSession(*store, "b");
  for (uint64_t seq = 1; seq <= 5; ++seq)
    ASSERT_EQ(Commit(*store, Frame(s, seq, static_cast<int64_t>(seq) * 100, 0.1 * seq)), "");
  ASSERT_EQ(Commit(*store, Frame(other, 1, 100, 9.0)), "");
  std::vector<v1::Pose> poses;
  ASSERT_EQ(store->LoadTrajectory(s, 200, 400, true, &poses), "");
  ASSERT_EQ(poses.size(), 3u);
  EXPECT_EQ(poses[0].seq(), 2u);
  EXPECT_DOUBLE_EQ(poses[2].tx(), 0.1 * 4);
  ASSERT_EQ(poses[0].information_size(), 36);
  EXPECT_EQ(poses[0].information(35), 35);
  std::optional<v1::Pose> before, after;
  ASSERT_EQ(store->LoadPosesAround(s, 250, &before, &after), "");
  ASSERT_TRUE(before && after);
  EXPECT_EQ(before->seq(), 2u);
  EXPECT_EQ(after->seq(), 3u);
  ASSERT_EQ(store->LoadPosesAround(s, 50, &before, &after), "");
  EXPECT_FALSE(before);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->seq(), 1u);
}

// Every field of a pose's health comes back as it was stored, and the lost and re-anchored
// frames are counted, so a restarted server reports what it reported before.
TEST_F(StoreTest, KeepsEveryHealthFieldAndCountsLostAndReanchoredFrames) {
  auto store = Open();
  const int64_t s = CreateSession(*store, "a");
  for (uint64_t seq = 1; seq <= 4; ++seq) {
    RegisteredFrame f = Frame(s, seq, static_cast<int64_t>(seq) * 100, 0.0);
    v1::PoseHealth* h = f.pose.mutable_health();
    h->set_tracked(seq != 3);
    h->set_lost(seq >= 2);
    h->set_reanchored(seq == 3);
    h->set_samples(static_cast<uint32_t>(1000 + seq));
    h->set_inliers(static_cast<uint32_t>(900 + seq));
    ASSERT_EQ(Commit(*store, std::move(f)), "");
  }
  std::vector<v1::Pose> poses;
  ASSERT_EQ(store->LoadTrajectory(s, 0, INT64_MAX, false, &poses), "");
  ASSERT_EQ(poses.size(), 4u);
  for (const v1::Pose& p : poses) {
    EXPECT_EQ(p.health().lost(), p.seq() >= 2) << p.seq();
    EXPECT_EQ(p.health().reanchored(), p.seq() == 3) << p.seq();
    EXPECT_EQ(p.health().samples(), 1000 + p.seq());
    EXPECT_EQ(p.health().inliers(), 900 + p.seq());
  }
  SessionCounts counts;
  ASSERT_EQ(store->LoadCounts(s, &counts), "");
  EXPECT_EQ(counts.frames_lost, 3u);
  EXPECT_EQ(counts.frames_reanchored, 1u);
  EXPECT_EQ(counts.frames_failed, 1u);
}

TEST_F(StoreTest, FindsMeshesInABoxThroughTheRTree) {
  auto store = Open();
  const int64_t s = CreateSession(*store, "a");
  for (uint64_t seq = 1; seq <= 3; ++seq) {
    RegisteredFrame f = Frame(s, seq, static_cast<int64_t>(seq), 0);
    MeshPiece piece;
    const float x = 10.0f * static_cast<float>(seq);  // pieces at x = 10, 20, 30
    piece.positions = {x, 0, 0, x + 1, 0, 0, x, 1, 0};
    piece.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1};
    piece.triangles = {0, 1, 2};
    piece.bounds = Eigen::AlignedBox3f(Eigen::Vector3f(x, 0, 0), Eigen::Vector3f(x + 1, 1, 0));
    f.mesh = piece;
    ASSERT_EQ(Commit(*store, f), "");
  }
  std::vector<MeshPiece> pieces;
  ASSERT_EQ(store->LoadMeshes(s, std::nullopt, &pieces), "");
  EXPECT_EQ(pieces.size(), 3u);
  ASSERT_EQ(
      store->LoadMeshes(
          s, Eigen::AlignedBox3f(Eigen::Vector3f(15, -1, -1), Eigen::Vector3f(25, 2, 1)), &pieces),
      "");
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_FLOAT_EQ(pieces[0].positions[0], 20.0f);
  EXPECT_EQ(pieces[0].triangles, (std::vector<uint32_t>{0, 1, 2}));
  // The box search runs on the R*Tree, not a scan of every piece.
  std::string error;
  auto db = Db::Open(path_, false, true, &error);
  ASSERT_TRUE(db) << error;
  Statement plan = db->Prepare(
      "EXPLAIN QUERY PLAN SELECT m.id FROM mesh_bounds b CROSS JOIN meshes m ON m.id = b.id "
      "WHERE m.session_id = 1 AND b.max_x >= 15 AND b.min_x <= 25");
  std::string text;
  while (plan.Step() == SQLITE_ROW) text += plan.Text(3) + "\n";
  EXPECT_NE(text.find("VIRTUAL TABLE INDEX"), std::string::npos) << text;
}

}  // namespace
}  // namespace sightline::server
