// Google Benchmark timings of the registration core on DP200-simulator frames of the furnished
// room (bench_frames.hpp): one line-of-sight ICP iteration, PrepareSurface, and Tracker::Track per
// frame, each at the DP200's 64x64 and at larger resolutions. Frames are rendered once per
// resolution, outside the timed loops.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "bench/bench_frames.hpp"
#include "core/line_of_sight_icp.hpp"
#include "core/sim/dp200_noise_model.hpp"
#include "core/surface_frame.hpp"
#include "core/tracker.hpp"
#include "core/tsdf_volume.hpp"
#include "io/frame_memory.hpp"

namespace sightline::bench {
namespace {

using Resolution = std::pair<int, int>;
constexpr Resolution kResolutions[] = {{64, 64}, {160, 120}, {320, 240}, {640, 480}};
constexpr double kPairStepM = 0.02;      // the two ICP frames are 2 cm apart (sideways)
constexpr double kSequenceStepM = 0.01;  // slow lateral motion for the tracker: 1 cm per frame
constexpr int kSequenceFrames = 8;       // played forth and back: every step is 1 cm

std::string Name(const char* benchmark, const Resolution& r, const char* suffix = "") {
  return std::string(benchmark) + "/" + std::to_string(r.first) + "x" + std::to_string(r.second) +
         suffix;
}

// Scene at the origin, model 2 cm to the right, both prepared; cached per resolution.
struct PreparedPair {
  core::CameraModel camera;
  core::RangeImage scene_image;
  core::SurfaceFrame model, scene;
  int model_samples = 0;  // model pixels with a normal and a sigma: what one iteration visits
};

const PreparedPair& Pair(const Resolution& r) {
  static std::map<Resolution, PreparedPair> cache;
  auto it = cache.find(r);
  if (it != cache.end()) return it->second;
  PreparedPair p;
  p.camera = ScaledCamera(r.first, r.second);
  const core::sim::Dp200Config sensor = SensorConfig(p.camera, /*seed=*/1);
  std::vector<core::RangeImage> frames =
      RenderRoom(sensor, {Translation(0, 0, 0), Translation(kPairStepM, 0, 0)});
  p.scene = core::PrepareSurface(frames[0], p.camera, sensor.noise);
  p.scene.planes = core::TrianglePlanes(p.scene);  // as the tracker gives its reference frames
  p.model = core::PrepareSurface(frames[1], p.camera, sensor.noise);
  p.scene_image = std::move(frames[0]);
  for (size_t k = 0; k < p.model.normals.size(); ++k)
    if (p.model.normals[k].allFinite() && std::isfinite(p.model.sigma_m[k])) ++p.model_samples;
  return cache.emplace(r, std::move(p)).first->second;
}

// The lateral sequence played 0, 1, ..., n-1, n-2, ..., 1 so that wrapping around stays 1 cm.
const std::vector<core::RangeImage>& Sequence(const Resolution& r) {
  static std::map<Resolution, std::vector<core::RangeImage>> cache;
  auto it = cache.find(r);
  if (it != cache.end()) return it->second;
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < kSequenceFrames; ++k) poses.push_back(Translation(k * kSequenceStepM, 0, 0));
  for (int k = kSequenceFrames - 2; k >= 1; --k)
    poses.push_back(Translation(k * kSequenceStepM, 0, 0));
  const core::sim::Dp200Config sensor = SensorConfig(ScaledCamera(r.first, r.second), /*seed=*/2);
  return cache.emplace(r, RenderRoom(sensor, poses)).first->second;
}

void BM_IcpIteration(benchmark::State& state, Resolution r) {
  const PreparedPair& p = Pair(r);
  core::IcpConfig config;
  config.max_iterations = 1;
  int inliers = 0;
  for (auto _ : state) {
    const core::IcpResult result =
        core::AlignLineOfSight(p.model, p.scene, Eigen::Isometry3d::Identity(), config);
    benchmark::DoNotOptimize(result.T_scene_model);
    inliers = result.inliers;
  }
  state.SetItemsProcessed(state.iterations() * p.model_samples);
  state.counters["model_samples"] = p.model_samples;
  state.counters["inliers"] = inliers;
}

// Ten iterations that never stop early (zero stop thresholds): with BM_IcpIteration this separates
// the per-iteration cost, (T10 - T1) / 9, from the per-call overhead (sample collection and the
// statistics pass at the solution), which one call with max_iterations = 1 also pays.
void BM_IcpTenIterations(benchmark::State& state, Resolution r) {
  const PreparedPair& p = Pair(r);
  core::IcpConfig config;
  config.max_iterations = 10;
  config.stop_translation_m = 0;
  config.stop_rotation_rad = 0;
  int iterations = 0;
  for (auto _ : state) {
    const core::IcpResult result =
        core::AlignLineOfSight(p.model, p.scene, Eigen::Isometry3d::Identity(), config);
    benchmark::DoNotOptimize(result.T_scene_model);
    iterations = result.iterations;
  }
  state.SetItemsProcessed(state.iterations() * p.model_samples * iterations);
  state.counters["icp_iterations"] = iterations;
}

void BM_PrepareSurface(benchmark::State& state, Resolution r) {
  const PreparedPair& p = Pair(r);
  const core::NoiseModel noise = core::sim::Dp200NoiseModel();
  for (auto _ : state) {
    core::SurfaceFrame frame = core::PrepareSurface(p.scene_image, p.camera, noise);
    benchmark::DoNotOptimize(frame.points.data());
  }
  state.SetItemsProcessed(state.iterations() * p.camera.PixelCount());
}

// Tracker::Track per frame (PrepareSurface or the pyramid included: the tracker does it).
void BM_TrackFrame(benchmark::State& state, Resolution r, core::TrackerConfig config) {
  const std::vector<core::RangeImage>& frames = Sequence(r);
  const core::CameraModel camera = ScaledCamera(r.first, r.second);
  core::Tracker tracker(camera, core::sim::Dp200NoiseModel(), config);
  tracker.Track(frames[0]);  // the first frame only becomes the reference
  size_t next = 1;
  double iterations = 0, inliers = 0, lost = 0;
  for (auto _ : state) {
    const core::TrackedFrame f = tracker.Track(frames[next]);
    next = (next + 1) % frames.size();
    iterations += f.icp.iterations;
    inliers += f.icp.inliers;
    lost += f.tracked ? 0 : 1;
  }
  state.SetItemsProcessed(state.iterations());  // frames
  state.counters["icp_iterations"] =
      benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
  state.counters["inliers"] = benchmark::Counter(inliers, benchmark::Counter::kAvgIterations);
  // Frames whose ICP did not converge (the tracker then keeps the prediction), as a fraction.
  state.counters["lost_ratio"] = benchmark::Counter(lost, benchmark::Counter::kAvgIterations);
}

// The frame-to-model map's two kernels on the scene frame of the pair, from its own pose: fusing
// it (the map already holds it once, so the block set is that of a running session), and
// rendering it with the frame as the hint (what the tracker does at each new reference).
void BM_TsdfIntegrate(benchmark::State& state, Resolution r) {
  const PreparedPair& p = Pair(r);
  core::TsdfVolume volume{core::TsdfConfig{}};
  const Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
  volume.Integrate(p.scene_image.range_m, p.camera, at);
  for (auto _ : state) volume.Integrate(p.scene_image.range_m, p.camera, at);
  state.counters["blocks"] = static_cast<double>(volume.block_count());
}

// threads 2: the render of `sightline track --model --threads 2` (half the rows on each core).
void BM_TsdfRender(benchmark::State& state, Resolution r, int threads) {
  const PreparedPair& p = Pair(r);
  core::TsdfVolume volume{core::TsdfConfig{}};
  const Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
  volume.Integrate(p.scene_image.range_m, p.camera, at);
  for (auto _ : state)
    benchmark::DoNotOptimize(volume.Render(p.camera, at, p.scene_image.range_m, threads));
}

void Register() {
  for (const Resolution& r : {Resolution{64, 64}, Resolution{320, 240}}) {
    benchmark::RegisterBenchmark(Name("BM_TsdfIntegrate", r).c_str(), BM_TsdfIntegrate, r)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(Name("BM_TsdfRender", r).c_str(), BM_TsdfRender, r, 1)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(Name("BM_TsdfRender", r, "/2threads").c_str(), BM_TsdfRender, r,
                                 2)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();  // CPU time would count only the calling thread
  }
  for (const Resolution& r : kResolutions) {
    benchmark::RegisterBenchmark(Name("BM_IcpIteration", r).c_str(), BM_IcpIteration, r)
        ->Unit(benchmark::kMicrosecond);
  }
  for (const Resolution& r : kResolutions) {
    benchmark::RegisterBenchmark(Name("BM_IcpTenIterations", r).c_str(), BM_IcpTenIterations, r)
        ->Unit(benchmark::kMicrosecond);
  }
  for (const Resolution& r : kResolutions) {
    benchmark::RegisterBenchmark(Name("BM_PrepareSurface", r).c_str(), BM_PrepareSurface, r)
        ->Unit(benchmark::kMillisecond);
  }
  const core::TrackerConfig paper;  // one level, start at the previous pose, every model pixel
  for (const Resolution& r : kResolutions) {
    benchmark::RegisterBenchmark(Name("BM_TrackFrame", r, "/paper_1level").c_str(), BM_TrackFrame,
                                 r, paper)
        ->Unit(benchmark::kMillisecond);
  }
  // Two ways to bound the cost of high-resolution frames: a fixed model stride, or a budget of
  // at most ~8000 model pixels per level (the frames are not halved here, so sensor pixels).
  core::TrackerConfig pyramid;
  pyramid.pyramid_levels = 3;
  pyramid.icp.model_stride = 2;
  core::TrackerConfig budget;
  budget.pyramid_levels = 3;
  budget.icp.max_samples = 8000;
  // The default tracker (core::DefaultTrackerConfig: 19200 sensor pixels, i.e. 19200 samples of
  // a 320x240 frame and 4800 of a 640x480 one tracked at 320x240; inv-var, Huber, freeze,
  // keyframes, recovery, frame-to-model), and without the map (sightline track --no-model).
  const core::TrackerConfig best = core::DefaultTrackerConfig();
  core::TrackerConfig no_model = best;
  no_model.model = false;
  for (const auto& [suffix, config] :
       {std::pair{"/pyramid3_stride2", pyramid}, std::pair{"/pyramid3_budget8k", budget},
        std::pair{"/default", best}, std::pair{"/default_no_model", no_model}}) {
    for (const Resolution& r : {Resolution{320, 240}, Resolution{640, 480}}) {
      benchmark::RegisterBenchmark(Name("BM_TrackFrame", r, suffix).c_str(), BM_TrackFrame, r,
                                   config)
          ->Unit(benchmark::kMillisecond);
    }
  }
}

}  // namespace
}  // namespace sightline::bench

int main(int argc, char** argv) {
  sightline::io::KeepFrameBuffersMapped();  // as the programs that track
  sightline::bench::Register();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
