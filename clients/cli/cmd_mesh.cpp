// `sightline mesh NAME -o map.ply [--bbox ...] [--decimate N] [--kind K] [--ascii-ply]`: a
// session's map mesh (Maps.GetMesh, streamed in chunks) merged into one PLY file.
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

#include "clients/cli/commands.hpp"
#include "clients/cli/flags.hpp"
#include "clients/cli/service_flags.hpp"
#include "clients/client/call.hpp"
#include "clients/client/map_fetch.hpp"
#include "clients/client/mesh_query.hpp"
#include "core/ply_writer.hpp"

namespace sightline::cli {
namespace {

constexpr FlagSpec kMeshFlags[] = {
    {"o", "FILE", "output PLY file (required)"},
    {"bbox", "x0,y0,z0,x1,y1,z1", "only the mesh inside this world-frame box, m (default all)"},
    {"decimate", "N", "about 1/N of the triangles (default 1: full resolution)"},
    {"kind", "K",
     "fused | keyframes: the fused surface of the session's map (the default for sessions that "
     "track against a map), or each keyframe's range mesh at its pose (overlapping sheets; the "
     "default without a map)"},
    {"ascii-ply", "", "write ASCII PLY (default binary little-endian)"},
    kServerFlag,
    kDeadlineFlag,
    kCaFlag,
    kCertFlag,
    kKeyFlag,
    kTokenFileFlag,
    kInsecurePlaintextFlag,
};

void PrintMeshUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: sightline mesh NAME -o MAP.ply [--bbox x0,y0,z0,x1,y1,z1] [--decimate N] "
               "[--kind fused|keyframes] [--ascii-ply] [--server HOST:PORT] [--deadline-ms MS]\n"
               "The map mesh of session NAME in its world frame, as one PLY file. The deadline "
               "covers the whole\ndownload: raise --deadline-ms for large maps.\n\n%s",
               FormatFlagHelp(kMeshFlags).c_str());
}

}  // namespace

int RunMesh(std::span<const std::string> args) {
  const ParsedFlags flags = ParseFlags(args, kMeshFlags);
  if (flags.help) {
    PrintMeshUsage(stdout);
    return kExitOk;
  }
  const CommandErrors report{"mesh"};
  if (!flags.ok()) return report.Usage(flags.error);
  std::string name;
  if (const std::string error = GetSessionName(flags, &name); !error.empty())
    return report.Usage(error);
  if (!flags.Has("o")) return report.Usage("-o FILE is required");
  const std::string& path = flags.values.find("o")->second;
  v1::MeshRequest request;
  request.set_session(name);
  if (flags.Has("bbox")) {
    const client::BoxParse box = client::ParseBox(flags.values.find("bbox")->second);
    if (!box.ok()) return report.Usage("--bbox: " + box.error);
    *request.mutable_box() = box.box;
  }
  int decimate = 1;
  if (const std::string error =
          GetInt(flags, "decimate", 1, 1, std::numeric_limits<int>::max(), &decimate);
      !error.empty())
    return report.Usage(error);
  request.set_decimate(static_cast<uint32_t>(decimate));
  if (flags.Has("kind")) {
    const std::string& kind = flags.values.find("kind")->second;
    if (kind == "fused")
      request.set_kind(v1::MESH_KIND_FUSED);
    else if (kind == "keyframes")
      request.set_kind(v1::MESH_KIND_KEYFRAMES);
    else
      return report.Usage("--kind: expected fused or keyframes, got '" + kind + "'");
  }
  client::CallOptions options;
  if (const std::string error = GetCallOptions(flags, &options); !error.empty())
    return report.Usage(error);

  core::TriangleMesh mesh;
  int chunks = 0;
  if (const std::string error = client::FetchMesh(options, request, &mesh, &chunks); !error.empty())
    return report.Failure(error);
  std::ofstream out(path, std::ios::binary);
  const bool ok =
      out && core::WritePly(out, mesh,
                            flags.Has("ascii-ply") ? core::PlyFormat::kAscii
                                                   : core::PlyFormat::kBinaryLittleEndian);
  if (!ok) return report.Failure(path + ": cannot write");
  out.close();
  if (!out) return report.Failure(path + ": cannot write");
  std::printf("mesh: wrote %s (%zu vertices, %zu triangles, %d chunk%s)\n", path.c_str(),
              mesh.vertices.size(), mesh.triangles.size(), chunks, chunks == 1 ? "" : "s");
  return kExitOk;
}

}  // namespace sightline::cli
