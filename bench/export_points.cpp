// Writes a dataset's frames as the metres every peer of bench/peers.sh tracks: read and
// range-corrected as `sightline track` reads them (io::DatasetReader, core::CorrectRange), then
// turned into sensor-frame points by core::ComputeVertexMap (radial ranges become points along
// their rays). The Open3D peer reads them (bench/peer_open3d_sequence.py --points), so on
// simulated DP200 sequences it sees what Sightline and the PCL peer see.
//
// Output in OUT_DIR: points.txt with one "timestamp file" line per frame, and per frame a file
// of little-endian float32 x y z triples, one per pixel in row-major order, NaN where invalid.
//
// Usage: sightline_bench_points DATASET_DIR OUT_DIR [--sensor 7scenes|tum|FILE]
#include <cstdio>
#include <fstream>
#include <string>

#include "bench/dataset_argument.hpp"
#include "core/range_correction.hpp"
#include "core/range_image.hpp"
#include "io/dataset.hpp"

namespace {

bool WritePoints(const std::string& path, const sightline::core::VertexMap& vertices) {
  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float));
  std::ofstream out(path, std::ios::binary);
  // float32 in the machine's order; every platform this builds for is little-endian.
  out.write(reinterpret_cast<const char*>(vertices.points.data()),
            static_cast<std::streamsize>(vertices.points.size() * sizeof(Eigen::Vector3f)));
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sightline;
  if (argc != 3 && !(argc == 5 && std::string(argv[3]) == "--sensor")) {
    std::fprintf(stderr,
                 "usage: sightline_bench_points DATASET_DIR OUT_DIR [--sensor 7scenes|tum|FILE]\n"
                 "  writes each frame's range-corrected points for the Open3D peer "
                 "(bench/peers.sh)\n");
    return 2;
  }
  std::string error;
  const std::optional<io::DatasetReader> opened =
      bench::OpenDatasetArgument(argv[1], argc == 5 ? argv[4] : nullptr, &error);
  if (!opened) {
    std::fprintf(stderr, "sightline_bench_points: %s\n", error.c_str());
    return 1;
  }
  const io::DatasetReader& dataset = *opened;
  const std::string dir = argv[2];
  const core::CameraModel& camera = dataset.Sensor().camera;
  std::ofstream list(dir + "/points.txt");
  list << "# " << camera.width << "x" << camera.height
       << " float32 x y z per pixel, row-major, sensor frame, m; NaN where invalid\n"
       << "# timestamp file\n";
  char stamp[32], name[32];
  for (int i = 0; i < dataset.FrameCount(); ++i) {
    const io::FrameLoadResult frame = dataset.LoadFrame(i);
    if (!frame.ok()) {
      std::fprintf(stderr, "sightline_bench_points: %s\n", frame.error.c_str());
      return 1;
    }
    const core::RangeImage image = core::CorrectRange(frame.image, dataset.Sensor().noise).image;
    std::snprintf(name, sizeof name, "%06d.xyz", i);
    if (!WritePoints(dir + "/" + name, core::ComputeVertexMap(image, camera))) {
      std::fprintf(stderr, "sightline_bench_points: cannot write %s/%s\n", dir.c_str(), name);
      return 1;
    }
    std::snprintf(stamp, sizeof stamp, "%.9f", dataset.TimestampsS()[i]);
    list << stamp << ' ' << name << '\n';
  }
  list.flush();
  if (!list) {
    std::fprintf(stderr, "sightline_bench_points: cannot write %s/points.txt\n", dir.c_str());
    return 1;
  }
  std::printf("sightline_bench_points: %d frames -> %s\n", dataset.FrameCount(), dir.c_str());
  return 0;
}
