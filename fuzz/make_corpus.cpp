// Writes the seed corpus of every fuzz target: small valid inputs (and a few near misses) in the
// layout each target expects. Usage: make_corpus <fuzz/corpus folder>. The files are checked in;
// run this again (fuzz/run.sh corpus) when a target's input layout changes.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "core/tsdf_volume.hpp"
#include "io/png16.hpp"
#include "io/png_rgb.hpp"
#include "io/sensor_file.hpp"
#include "proto/wire/convert.hpp"
#include "proto/wire/frame_codec.hpp"
#include "robot_agent/spool_record.hpp"
#include "server/map_snapshot_codec.hpp"
#include "sightline/v1/ingest.pb.h"
#include "sightline/v1/maps.pb.h"
#include "sightline/v1/sessions.pb.h"

namespace fs = std::filesystem;
using namespace sightline;

namespace {

fs::path g_root;

void Put(const std::string& target, const std::string& name, const std::string& bytes) {
  const fs::path dir = g_root / target;
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::cerr << "make_corpus: cannot write " << (dir / name) << "\n";
    std::exit(1);
  }
}

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A tilted plane 1..2 m away with a few invalid pixels; intensity optional.
core::RangeImage Plane(int width, int height, bool with_intensity) {
  core::RangeImage image(width, height, with_intensity);
  image.t_capture_ns = 1'000'000'000;
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const int i = image.Index(u, v);
      image.range_m[i] = (u + v) % 7 == 3 ? NAN : 1.0f + 0.01f * u + 0.005f * v;
      if (with_intensity) image.intensity[i] = 100.0f + static_cast<float>(i % 50);
    }
  return image;
}

// The length-prefixed layout of fuzz::Fields.
std::string Fields(const std::vector<std::string>& fields) {
  std::string out;
  for (const std::string& f : fields) {
    const size_t n = std::min<size_t>(f.size(), 0xFFFF);
    out += static_cast<char>(n & 0xFF);
    out += static_cast<char>(n >> 8);
    out.append(f, 0, n);
  }
  return out;
}

std::string Png16(int width, int height, uint16_t base) {
  io::Image16 image{width, height, {}};
  for (int i = 0; i < width * height; ++i)
    image.pixels.push_back(static_cast<uint16_t>(i % 5 == 0 ? 0 : base + 37 * i));
  const fs::path tmp = fs::temp_directory_path() / "sightline-make-corpus.png";
  if (!io::WritePng16(tmp.string(), image).empty()) std::exit(1);
  return Slurp(tmp);
}

std::string PngRgb(int width, int height) {
  const core::RgbImage image(width, height, 128);
  const fs::path tmp = fs::temp_directory_path() / "sightline-make-corpus-rgb.png";
  if (!io::WritePngRgb(tmp.string(), image).empty()) std::exit(1);
  return Slurp(tmp);
}

// An intensity-dependent noise model (the kind `sightline calibrate` writes).
core::NoiseModel IntensityNoise() {
  core::NoiseModel noise;
  noise.kind = core::NoiseKind::kIntensity;
  noise.sigma_of_intensity = core::CubicSpline({50, 200, 1000, 4000}, {0.02, 0.008, 0.004, 0.003});
  noise.bias_of_intensity = core::CubicSpline({50, 200, 1000, 4000}, {0.01, 0.004, 0.0, -0.002});
  noise.min_intensity = 50;
  noise.max_intensity = 4000;
  if (!noise.Validate().empty()) {
    std::cerr << "make_corpus: " << noise.Validate() << "\n";
    std::exit(1);
  }
  return noise;
}

io::SensorDescription SmallSensor(int width, int height) {
  io::SensorDescription sensor = *io::SensorPreset("tum");
  sensor.camera.width = width;
  sensor.camera.height = height;
  sensor.camera.cx = (width - 1) / 2.0;
  sensor.camera.cy = (height - 1) / 2.0;
  return sensor;
}

std::string CameraPrefix(int width, int height) {
  return {static_cast<char>(width - 1), static_cast<char>(height - 1)};
}

void FrameDecode() {
  const auto put = [](const std::string& name, int w, int h, const v1::Frame& frame) {
    Put("fuzz_frame_decode", name, CameraPrefix(w, h) + frame.SerializeAsString());
  };
  put("raw-4x3", 4, 3, wire::EncodeFrame(Plane(4, 3, false), 1, false));
  put("zstd-8x6-intensity", 8, 6, wire::EncodeFrame(Plane(8, 6, true), 2, true));
  put("raw-16x12-intensity", 16, 12, wire::EncodeFrame(Plane(16, 12, true), 3, false));
  put("zstd-64x48", 64, 48, wire::EncodeFrame(Plane(64, 48, false), 4, true));
  put("zstd-1x1", 1, 1, wire::EncodeFrame(Plane(1, 1, false), 5, true));
  put("camera-mismatch", 8, 8, wire::EncodeFrame(Plane(8, 6, false), 6, true));
  v1::Frame bad_crc = wire::EncodeFrame(Plane(4, 3, false), 7, false);
  bad_crc.set_crc32c(bad_crc.crc32c() ^ 1);
  put("bad-crc", 4, 3, bad_crc);
  // The same frames with the harness setting the CRC (flag 0x80 on the first byte).
  const auto put_fixed = [](const std::string& name, int w, int h, const v1::Frame& frame) {
    std::string prefix = CameraPrefix(w, h);
    prefix[0] = static_cast<char>(prefix[0] | 0x80);
    Put("fuzz_frame_decode", name, prefix + frame.SerializeAsString());
  };
  put_fixed("crc-set-raw-8x6-intensity", 8, 6, wire::EncodeFrame(Plane(8, 6, true), 8, false));
  put_fixed("crc-set-zstd-16x12", 16, 12, wire::EncodeFrame(Plane(16, 12, false), 9, true));
  put_fixed("crc-set-bad-crc", 4, 3, bad_crc);
}

void IngestRequest() {
  v1::IngestRequest hello;
  hello.mutable_hello()->set_session("robot-run");
  hello.mutable_hello()->set_boot_epoch(1765674000000000);
  hello.mutable_hello()->set_first_unacked_seq(1);
  Put("fuzz_ingest_request", "hello", hello.SerializeAsString());
  v1::IngestRequest gap;
  gap.mutable_gap()->set_from_seq(3);
  gap.mutable_gap()->set_to_seq(5);
  Put("fuzz_ingest_request", "gap", gap.SerializeAsString());
  v1::IngestRequest raw, zstd;
  *raw.mutable_frame() = wire::EncodeFrame(Plane(16, 12, true), 1, false);
  *zstd.mutable_frame() = wire::EncodeFrame(Plane(16, 12, false), 2, true);
  Put("fuzz_ingest_request", "frame-raw", raw.SerializeAsString());
  Put("fuzz_ingest_request", "frame-zstd", zstd.SerializeAsString());
  Put("fuzz_ingest_request", "empty", "");
}

void ServiceRequests() {
  v1::CreateSessionRequest create;
  create.set_name("robot-run");
  const io::SensorDescription sensor = SmallSensor(64, 48);
  *create.mutable_sensor()->mutable_camera() = wire::ToProto(sensor.camera);
  *create.mutable_sensor()->mutable_noise() = wire::ToProto(sensor.noise);
  Put("fuzz_service_requests", "create-default", std::string(1, '\0') + create.SerializeAsString());
  create.mutable_tracker()->set_method(v1::TRACKING_METHOD_PAPER);
  *create.mutable_sensor()->mutable_noise() = wire::ToProto(IntensityNoise());
  create.set_retention(v1::FRAME_RETENTION_ALL);
  Put("fuzz_service_requests", "create-paper-intensity-noise",
      std::string(1, '\0') + create.SerializeAsString());
  create.mutable_tracker()->CopyFrom(wire::DefaultTrackerParameters());
  Put("fuzz_service_requests", "create-custom", std::string(1, '\0') + create.SerializeAsString());
  v1::MeshRequest mesh;
  mesh.set_session("robot-run");
  Put("fuzz_service_requests", "mesh-all", std::string(1, '\1') + mesh.SerializeAsString());
  v1::Box* box = mesh.mutable_box();
  box->set_min_x(0.1);
  box->set_min_y(0.1);
  box->set_min_z(0.5);
  box->set_max_x(0.7);
  box->set_max_y(0.9);
  box->set_max_z(1.5);
  mesh.set_decimate(4);
  mesh.set_max_chunk_triangles(8);
  Put("fuzz_service_requests", "mesh-box-decimate",
      std::string(1, '\1') + mesh.SerializeAsString());
}

// One fuzz_session item: [kind][seq step][time step][base][scale][holes][pattern...].
std::string SessionItem(int kind, int seq_step, int base) {
  std::string item = {
      static_cast<char>(kind), static_cast<char>(seq_step), 33, static_cast<char>(base), 20, 0};
  for (int i = 0; i < 29; ++i) item += static_cast<char>(37 * i % 251 + 4);
  return item;
}

void Session() {
  v1::CreateSessionRequest create;
  create.set_name("robot-run");
  const io::SensorDescription sensor = SmallSensor(64, 48);
  *create.mutable_sensor()->mutable_camera() = wire::ToProto(sensor.camera);
  *create.mutable_sensor()->mutable_noise() = wire::ToProto(sensor.noise);
  const auto put = [](const std::string& name, const v1::CreateSessionRequest& request,
                      std::vector<std::string> items) {
    items.insert(items.begin(), request.SerializeAsString());
    Put("fuzz_session", name, Fields(items));
  };
  const std::vector<std::string> moving = {SessionItem(0, 1, 40), SessionItem(0, 1, 41),
                                           SessionItem(1, 1, 42), SessionItem(0, 1, 44),
                                           SessionItem(0, 1, 45)};
  put("default-five-frames", create, moving);
  put("gap-resend-duplicate", create,
      {SessionItem(0, 1, 40), SessionItem(2, 2, 0), SessionItem(0, 1, 41), SessionItem(3, 0, 0),
       SessionItem(0, 0, 60), SessionItem(0, 3, 42)});
  v1::CreateSessionRequest paper = create;
  paper.mutable_tracker()->set_method(v1::TRACKING_METHOD_PAPER);
  *paper.mutable_sensor()->mutable_noise() = wire::ToProto(IntensityNoise());
  paper.set_retention(v1::FRAME_RETENTION_KEYFRAMES);
  put("paper-intensity-noise-keyframes", paper, moving);
  // Issue 32, finding 1: intrinsics that crashed the server on a session's second frame.
  const std::pair<const char*, void (*)(v1::Camera*)> absurd[] = {
      {"fx-1e12", [](v1::Camera* c) { c->set_fx(1e12); }},
      {"fx-1e20", [](v1::Camera* c) { c->set_fx(1e20); }},
      {"fx-1e308", [](v1::Camera* c) { c->set_fx(1e308); }},
      {"cx-plus-1e12", [](v1::Camera* c) { c->set_cx(1e12); }},
      {"cx-minus-1e12", [](v1::Camera* c) { c->set_cx(-1e12); }},
      {"cy-1e20", [](v1::Camera* c) { c->set_cy(1e20); }},
  };
  for (const auto& [name, change] : absurd) {
    v1::CreateSessionRequest bad = create;
    change(bad.mutable_sensor()->mutable_camera());
    put(std::string("finding1-") + name, bad, moving);
  }
}

void Png() {
  Put("fuzz_png16", "gray16-8x6", std::string(1, '\1') + Png16(8, 6, 1000));
  Put("fuzz_png16", "gray16-1x1", std::string(1, '\1') + Png16(1, 1, 65535));
  Put("fuzz_png16", "gray16-3x2-as-is", std::string(1, '\0') + Png16(3, 2, 7));
  Put("fuzz_png16", "rgb-2x2", std::string(1, '\1') + PngRgb(2, 2));
}

void Dataset() {
  const std::string sensor = io::SaveSensorJson(SmallSensor(8, 6));
  const std::string depth = "# timestamp filename\n0.000000 depth/0.png\n0.033000 depth/1.png\n";
  const std::string intensity = "0.001 intensity/0.png\n";
  const std::string truth =
      "# timestamp tx ty tz qx qy qz qw\n0.0 0 0 0 0 0 0 1\n0.033 0.01 0 0 0 0 0 1\n";
  const std::string png0 = Png16(8, 6, 1000), png1 = Png16(8, 6, 2000), ipng = Png16(8, 6, 10);
  Put("fuzz_dataset", "full",
      Fields({std::string(1, '\0'), sensor, depth, intensity, truth, png0, png1, ipng}));
  Put("fuzz_dataset", "supplied-sensor",
      Fields({std::string(1, '\1'), "", depth, "", "", png0, png1, ""}));
  Put("fuzz_dataset", "wrong-size",
      Fields({std::string(1, '\1'), "", "0 depth/0.png\n", "", "", Png16(4, 4, 1), "", ""}));
  Put("fuzz_dataset", "preset-intrinsics",
      Fields(
          {std::string(1, '\3'), "", depth, "", "", png0, png1, "", "7 0 3.5\n0 7 2.5\n0 0 1\n"}));
  Put("fuzz_dataset", "seven-scenes-layout",
      Fields({std::string(1, '\3'), "", "", "", "", "", "", "", "7 0 3.5\n0 7 2.5\n0 0 1\n", png0,
              "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"}));
}

void SensorJson() {
  Put("fuzz_sensor_json", "sensor-tum",
      std::string(1, '\0') + io::SaveSensorJson(*io::SensorPreset("tum")));
  Put("fuzz_sensor_json", "sensor-7scenes",
      std::string(1, '\0') + io::SaveSensorJson(*io::SensorPreset("7scenes")));
  io::SensorDescription radial = SmallSensor(64, 64);
  radial.noise = IntensityNoise();
  radial.camera.range_kind = core::RangeKind::kRadial;
  Put("fuzz_sensor_json", "sensor-intensity-noise",
      std::string(1, '\0') + io::SaveSensorJson(radial));
  Put("fuzz_sensor_json", "noise-kinect",
      std::string(1, '\1') + io::SaveNoiseModelJson(core::KinectDepthNoise()));
  Put("fuzz_sensor_json", "noise-intensity",
      std::string(1, '\1') + io::SaveNoiseModelJson(IntensityNoise()));
}

std::string Records(uint64_t epoch, uint64_t first_seq, int count) {
  std::string out;
  for (int k = 0; k < count; ++k) {
    const uint64_t seq = first_seq + static_cast<uint64_t>(k);
    out += agent::EncodeSpoolRecord(
        epoch, seq, wire::EncodeFrame(Plane(4, 3, false), seq, true).SerializeAsString());
  }
  return out;
}

void Spool() {
  const std::string three = Records(1, 1, 3);
  Put("fuzz_spool_segment", "three-records", three);
  Put("fuzz_spool_segment", "torn-tail", three.substr(0, three.size() - 5));
  Put("fuzz_spool_segment", "other-epoch", Records(2, 1, 1));
  Put("fuzz_spool_segment", "empty", "");

  const std::string state =
      "sightline-agent-spool 1\nsession fuzz\nsource sim\nepoch 1\nnext_seq 4\nacked_through 0\n";
  Put("fuzz_spool_recovery", "one-segment", Fields({state, three}));
  const std::string state2 =
      "sightline-agent-spool 1\nsession fuzz\nsource sim\nepoch 1\nnext_seq 1004\n"
      "acked_through 1\ngap 4 1000\n";
  Put("fuzz_spool_recovery", "gap-two-segments", Fields({state2, three, Records(1, 1001, 3)}));
  Put("fuzz_spool_recovery", "hole-and-torn-tail",
      Fields({state2, three.substr(0, 40), Records(1, 1001, 2), Records(1, 2001, 1)}));
  Put("fuzz_spool_recovery", "fresh", Fields({}));
  // Found by the fuzzer: acked_through 2^64-1 wrapped next_seq around to 0.
  Put("fuzz_spool_recovery", "regression-acked-wraps",
      Fields({"sightline-agent-spool 1\nsession fuzz\nsource sim\nepoch 1\n"
              "acked_through 18446744073709551615\n",
              three}));
  Put("fuzz_spool_recovery", "largest-seq",
      Fields({"sightline-agent-spool 1\nsession fuzz\nsource sim\nepoch 1\n"
              "acked_through 4611686018427387904\n"}));
}

// A map of a plane 30 cm ahead of a 4x3 camera, fused twice, and its render as the keyframe
// (a few blocks: a small seed keeps the fuzzer fast).
void MapSnapshot() {
  core::CameraModel camera;
  camera.width = 4;
  camera.height = 3;
  camera.fx = camera.fy = 3;
  camera.cx = 1.5;
  camera.cy = 1;
  camera.range_kind = core::RangeKind::kZDepth;
  const std::vector<float> plane(static_cast<size_t>(camera.PixelCount()), 0.3f);
  core::TsdfVolume volume{core::TsdfConfig{}};
  volume.Integrate(plane, camera, Eigen::Isometry3d::Identity());
  volume.Integrate(plane, camera, Eigen::Isometry3d::Identity());
  core::TrackerMapSnapshot snapshot;
  snapshot.frames = 2;
  snapshot.map = volume.State();
  core::TrackerMapSnapshot::Keyframe keyframe;
  keyframe.index = 1;
  keyframe.rendered.width = camera.width;
  keyframe.rendered.height = camera.height;
  keyframe.rendered.range_m = volume.Render(camera, Eigen::Isometry3d::Identity(), plane);
  keyframe.rendered.intensity.assign(plane.size(), 40.0f);
  snapshot.keyframes.push_back(keyframe);
  Put("fuzz_map_snapshot", "payload-plane",
      std::string(1, '\0') + server::EncodeMapSnapshotPayload(snapshot));
  Put("fuzz_map_snapshot", "blob-plane",
      std::string(1, '\1') + server::EncodeMapSnapshot(snapshot));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_corpus <fuzz/corpus folder>\n";
    return 2;
  }
  g_root = argv[1];
  FrameDecode();
  IngestRequest();
  ServiceRequests();
  Session();
  Png();
  Dataset();
  MapSnapshot();
  SensorJson();
  Spool();
  std::cout << "make_corpus: seeds written under " << g_root.string() << "\n";
  return 0;
}
