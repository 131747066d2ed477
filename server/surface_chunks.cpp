#include "server/surface_chunks.hpp"

#include "server/blob_pack.hpp"

namespace sightline::server {
namespace {

std::string Remove(Db& db, int64_t session_id, uint64_t block) {
  const int64_t key = static_cast<int64_t>(block);
  std::string e = db.Prepare(
                        "DELETE FROM surface_bounds WHERE id IN (SELECT id FROM surface_chunks "
                        "WHERE session_id = ? AND block_key = ?)")
                      .Bind(1, session_id)
                      .Bind(2, key)
                      .Run();
  if (e.empty())
    e = db.Prepare("DELETE FROM surface_chunks WHERE session_id = ? AND block_key = ?")
            .Bind(1, session_id)
            .Bind(2, key)
            .Run();
  return e;
}

std::vector<float> Flatten(const std::vector<Eigen::Vector3f>& v) {
  std::vector<float> out;
  out.reserve(3 * v.size());
  for (const Eigen::Vector3f& p : v) out.insert(out.end(), {p.x(), p.y(), p.z()});
  return out;
}

std::vector<Eigen::Vector3f> Unflatten(const std::vector<float>& v) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(v.size() / 3);
  for (size_t i = 0; i + 2 < v.size(); i += 3) out.emplace_back(v[i], v[i + 1], v[i + 2]);
  return out;
}

}  // namespace

std::string ApplySurface(Db& db, const SurfaceRecord& record) {
  for (const uint64_t block : record.removed)
    if (std::string e = Remove(db, record.session_id, block); !e.empty()) return e;
  for (const core::SurfacePiece& piece : record.changed) {
    if (std::string e = Remove(db, record.session_id, piece.block); !e.empty()) return e;
    std::vector<uint32_t> triangles;
    triangles.reserve(3 * piece.triangles.size());
    for (const Eigen::Vector3i& t : piece.triangles)
      triangles.insert(triangles.end(), {static_cast<uint32_t>(t[0]), static_cast<uint32_t>(t[1]),
                                         static_cast<uint32_t>(t[2])});
    Statement s = db.Prepare(
        "INSERT INTO surface_chunks (session_id, block_key, vertex_count, triangle_count, edges, "
        "positions, normals, triangles) VALUES (?,?,?,?,?,?,?,?)");
    s.Bind(1, record.session_id).Bind(2, static_cast<int64_t>(piece.block));
    s.Bind(3, static_cast<int64_t>(piece.positions.size()));
    s.Bind(4, static_cast<int64_t>(piece.triangles.size()));
    s.BindBlob(5, PackVector(piece.edges)).BindBlob(6, PackVector(Flatten(piece.positions)));
    s.BindBlob(7, PackVector(Flatten(piece.normals))).BindBlob(8, PackVector(triangles));
    if (std::string e = s.Run(); !e.empty()) return e;
    const Eigen::AlignedBox3f box = piece.Bounds();
    Statement b = db.Prepare(
        "INSERT INTO surface_bounds (id, min_x, max_x, min_y, max_y, min_z, max_z) "
        "VALUES (?,?,?,?,?,?,?)");
    b.Bind(1, db.LastInsertRowId());
    for (int axis = 0; axis < 3; ++axis)
      b.Bind(2 + 2 * axis, double{box.min()[axis]}).Bind(3 + 2 * axis, double{box.max()[axis]});
    if (std::string e = b.Run(); !e.empty()) return e;
  }
  return "";
}

std::string LoadSurfacePieces(Db& db, int64_t session_id,
                              const std::optional<Eigen::AlignedBox3f>& box,
                              std::vector<core::SurfacePiece>* out) {
  std::string sql = "SELECT c.block_key, c.edges, c.positions, c.normals, c.triangles FROM ";
  sql += box ? "surface_bounds b CROSS JOIN surface_chunks c ON c.id = b.id" : "surface_chunks c";
  sql += " WHERE c.session_id = ?";
  if (box)
    sql +=
        " AND b.max_x >= ? AND b.min_x <= ? AND b.max_y >= ? AND b.min_y <= ? AND "
        "b.max_z >= ? AND b.min_z <= ?";
  Statement q = db.Prepare(sql);
  q.Bind(1, session_id);
  if (box)
    for (int axis = 0; axis < 3; ++axis)
      q.Bind(2 + 2 * axis, double{box->min()[axis]}).Bind(3 + 2 * axis, double{box->max()[axis]});
  out->clear();
  int rc;
  while ((rc = q.Step()) == SQLITE_ROW) {
    core::SurfacePiece piece;
    piece.block = static_cast<uint64_t>(q.Int(0));
    piece.edges = UnpackVector<uint64_t>(q.Blob(1));
    piece.positions = Unflatten(UnpackVector<float>(q.Blob(2)));
    piece.normals = Unflatten(UnpackVector<float>(q.Blob(3)));
    const std::vector<uint32_t> t = UnpackVector<uint32_t>(q.Blob(4));
    const size_t n = piece.positions.size();
    if (piece.edges.size() != n || piece.normals.size() != n) return "a damaged surface chunk";
    for (size_t i = 0; i + 2 < t.size(); i += 3) {
      if (t[i] >= n || t[i + 1] >= n || t[i + 2] >= n) return "a damaged surface chunk";
      piece.triangles.emplace_back(t[i], t[i + 1], t[i + 2]);
    }
    out->push_back(std::move(piece));
  }
  if (rc == SQLITE_INTERRUPT) return "the query took longer than its budget";
  return rc == SQLITE_DONE ? "" : db.LastError();
}

std::string DeleteSurface(Db& db, int64_t session_id) {
  std::string e = db.Prepare(
                        "DELETE FROM surface_bounds WHERE id IN (SELECT id FROM surface_chunks "
                        "WHERE session_id = ?)")
                      .Bind(1, session_id)
                      .Run();
  if (e.empty())
    e = db.Prepare("DELETE FROM surface_chunks WHERE session_id = ?").Bind(1, session_id).Run();
  return e;
}

}  // namespace sightline::server
