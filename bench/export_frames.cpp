// Writes the benchmark's 640x480 ICP pair (bench_frames.hpp: room, exposure 3, seed 1; model 2 cm
// right of the scene) as ASCII PLY point clouds in the sensor frame, for the peer comparison
// (peer_open3d.py): OUT_DIR/scene.ply, OUT_DIR/model.ply. Usage: sightline_bench_export OUT_DIR
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "bench/bench_frames.hpp"

namespace {

bool WritePoints(const std::string& path, const sightline::core::RangeImage& image,
                 const sightline::core::CameraModel& camera) {
  const sightline::core::VertexMap vertices = sightline::core::ComputeVertexMap(image, camera);
  int valid = 0;
  for (const Eigen::Vector3f& p : vertices.points) valid += p.allFinite() ? 1 : 0;
  std::ofstream out(path);
  out << "ply\nformat ascii 1.0\nelement vertex " << valid
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const Eigen::Vector3f& p : vertices.points)
    if (p.allFinite()) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sightline;
  if (argc != 2) {
    std::fprintf(stderr, "usage: sightline_bench_export OUT_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  const core::CameraModel camera = bench::ScaledCamera(640, 480);
  const auto frames =
      bench::RenderRoom(bench::SensorConfig(camera, /*seed=*/1),
                        {bench::Translation(0, 0, 0), bench::Translation(0.02, 0, 0)});
  if (!WritePoints(dir + "/scene.ply", frames[0], camera) ||
      !WritePoints(dir + "/model.ply", frames[1], camera)) {
    std::fprintf(stderr, "sightline_bench_export: cannot write to %s\n", dir.c_str());
    return 1;
  }
  return 0;
}
