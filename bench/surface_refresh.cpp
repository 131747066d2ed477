// What keeping a session's fused surface costs: a dataset tracked with the default pipeline, as a
// server session runs it, and every `every` frames core::SurfaceExtractor::Update on the
// tracker's map, as Session::RefreshSurface does. Prints the refresh times (median, mean, p95,
// max), their cost per frame, and one whole extraction at the end for comparison.
//   sightline_bench_surface DATASET_DIR [--sensor NAME|FILE] [--every N] [--frames N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench/dataset_argument.hpp"
#include "core/frame_filter.hpp"
#include "core/surface_extraction.hpp"
#include "core/tracking_pipeline.hpp"

using namespace sightline;

namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::printf(
        "usage: sightline_bench_surface DATASET_DIR [--sensor NAME|FILE] [--every N] "
        "[--frames N]\n");
    return argc < 2 ? 2 : 0;
  }
  const char* sensor = nullptr;
  int every = 10, max_frames = 0;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--sensor")
      sensor = argv[i + 1];
    else if (flag == "--every")
      every = std::max(1, std::atoi(argv[i + 1]));
    else if (flag == "--frames")
      max_frames = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "unknown flag %s\n", argv[i]);
      return 2;
    }
  }
  std::string error;
  std::optional<io::DatasetReader> reader = bench::OpenDatasetArgument(argv[1], sensor, &error);
  if (!reader) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  const core::PipelineConfig config = core::DefaultPipelineConfig();
  core::TrackingPipeline pipeline(reader->Sensor().camera, reader->Sensor().noise, config);
  core::FrameFilter filter(config.filter, reader->Sensor().noise);
  core::FusedSurfaceConfig surface_config;
  surface_config.keep_dropped_blocks = true;  // as the server's sessions
  core::SurfaceExtractor surface(config.tracker.tsdf, surface_config);
  const int frames =
      max_frames > 0 ? std::min(max_frames, reader->FrameCount()) : reader->FrameCount();
  std::vector<double> refresh_ms, track_ms;
  std::vector<int> meshed;
  for (int i = 0; i < frames; ++i) {
    const io::FrameLoadResult loaded = reader->LoadFrame(i);
    if (!loaded.error.empty()) continue;
    const core::FrameFilterResult filtered = filter.Apply(loaded.image);
    auto t0 = std::chrono::steady_clock::now();
    pipeline.Track(filtered.image);
    track_ms.push_back(MsSince(t0));
    if ((i + 1) % every == 0 || i + 1 == frames) {
      t0 = std::chrono::steady_clock::now();
      const core::SurfaceUpdate update = surface.Update(*pipeline.tracker().Map());
      refresh_ms.push_back(MsSince(t0));
      meshed.push_back(update.meshed);
    }
  }
  double sum = 0, track_sum = 0;
  for (double ms : refresh_ms) sum += ms;
  for (double ms : track_ms) track_sum += ms;
  std::vector<double> blocks(meshed.begin(), meshed.end());
  auto t0 = std::chrono::steady_clock::now();
  const core::TriangleMesh whole = core::ExtractSurface(*pipeline.tracker().Map(), surface_config);
  const double whole_ms = MsSince(t0);
  const core::TriangleMesh kept = surface.Mesh();
  const bool same = kept.vertices == whole.vertices && kept.triangles == whole.triangles;
  std::printf(
      "frames %d, tracking %.2f ms/frame mean; refresh every %d frames: %zu refreshes, "
      "ms median %.1f mean %.1f p95 %.1f max %.1f (blocks meshed median %.0f max %.0f); "
      "%.2f ms per frame; one whole extraction %.1f ms (%zu blocks, %zu triangles; the "
      "refreshed surface %s it, %zu triangles)\n",
      frames, track_sum / std::max<size_t>(1, track_ms.size()), every, refresh_ms.size(),
      Quantile(refresh_ms, 0.5), sum / std::max<size_t>(1, refresh_ms.size()),
      Quantile(refresh_ms, 0.95), Quantile(refresh_ms, 1.0), Quantile(blocks, 0.5),
      Quantile(blocks, 1.0), sum / frames, whole_ms, pipeline.tracker().Map()->block_count(),
      whole.triangles.size(), same ? "equals" : "differs from", kept.triangles.size());
  return 0;
}
