// Peer tracker for bench/peers.sh: a projective point-to-plane ICP assembled from PCL 1.13 parts,
// as a PCL user would track a depth sequence frame to frame:
//   - each frame: organized point cloud at full resolution, normals by
//     pcl::IntegralImageNormalEstimation (average 3-D gradient);
//   - the new frame (every 4th pixel in u and v of a 640x480 frame, ~19k points) is aligned to
//     the previous one:
//     pcl::registration::CorrespondenceEstimationOrganizedProjection (projective association
//     into the previous frame's image, as KinectFusion), pairs beyond 10 cm dropped,
//     pcl::registration::TransformationEstimationPointToPlaneLLS, at most 30 iterations, until a
//     step is under 0.1 mm and 0.1 mrad (Sightline's stop rule), starting from no motion;
//   - T_world_i = T_world_{i-1} T_{i-1,i}, the first pose at ground truth's first (as
//     `sightline track`).
// The frames are read and range-corrected as `sightline track` reads them (io::DatasetReader,
// core::CorrectRange), then turned into z-depth points by core::ComputeVertexMap, so every peer
// sees the same metres. Single-threaded. Prints ms/frame (median, p95; loading excluded).
//
// Usage: sightline_peer_pcl DATASET_DIR OUT.tum [--sensor 7scenes|tum|FILE]
#include <pcl/common/transforms.h>
#include <pcl/features/integral_image_normal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/correspondence_estimation_organized_projection.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "bench/dataset_argument.hpp"
#include "core/range_correction.hpp"
#include "core/range_image.hpp"
#include "core/se3.hpp"
#include "core/tum_format.hpp"
#include "io/dataset.hpp"
#include "io/frame_memory.hpp"

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
// Every 4th pixel of a 640 px wide frame (~19k points), the same field of view at any width.
int SourceStride(uint32_t width) { return std::max(1, static_cast<int>(width) / 160); }
constexpr double kMaxPairDistanceM = 0.10;
constexpr int kMaxIterations = 30;
constexpr double kStopTranslationM = 1e-4, kStopRotationRad = 1e-4;

// The organized cloud of a frame, with normals; invalid pixels are NaN points.
Cloud::Ptr OrganizedCloud(const sightline::core::RangeImage& image,
                          const sightline::core::CameraModel& camera) {
  const sightline::core::VertexMap vertices = sightline::core::ComputeVertexMap(image, camera);
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  xyz->width = static_cast<uint32_t>(image.width);
  xyz->height = static_cast<uint32_t>(image.height);
  xyz->is_dense = false;
  xyz->resize(static_cast<size_t>(image.width) * image.height);
  for (size_t k = 0; k < xyz->size(); ++k) {
    const Eigen::Vector3f& p = vertices.points[k];
    (*xyz)[k].x = p.x(), (*xyz)[k].y = p.y(), (*xyz)[k].z = p.z();
  }
  pcl::PointCloud<pcl::Normal> normals;
  pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal> estimation;
  estimation.setNormalEstimationMethod(estimation.AVERAGE_3D_GRADIENT);
  // Depth changes beyond this factor of the depth break a neighbourhood: 2 % (PCL's examples for
  // Kinect frames) rejects nearly every pixel of a noisy ToF frame, 5 % keeps them.
  estimation.setMaxDepthChangeFactor(0.05f);
  // 10 px at 640 px wide, as PCL's examples for Kinect frames; the same field of view elsewhere,
  // but at least 4 px (at 2 px PCL 1.13 returns no normal at all on a 64x64 frame).
  estimation.setNormalSmoothingSize(std::max(4.0f, static_cast<float>(image.width) / 64));
  estimation.setInputCloud(xyz);
  estimation.compute(normals);
  Cloud::Ptr cloud(new Cloud);
  pcl::concatenateFields(*xyz, normals, *cloud);
  return cloud;
}

// Every SourceStride()-th valid pixel with a normal: the points aligned to the previous frame.
Cloud::Ptr SourcePoints(const Cloud& organized) {
  Cloud::Ptr out(new Cloud);
  const uint32_t stride = static_cast<uint32_t>(SourceStride(organized.width));
  for (uint32_t v = 0; v < organized.height; v += stride)
    for (uint32_t u = 0; u < organized.width; u += stride) {
      const pcl::PointNormal& p = organized.at(u, v);
      if (std::isfinite(p.z) && std::isfinite(p.normal_x)) out->points.push_back(p);
    }
  out->width = static_cast<uint32_t>(out->points.size());
  out->height = 1;
  out->is_dense = true;
  return out;
}

// T_target_source by projective point-to-plane ICP from the identity.
Eigen::Matrix4f Align(const Cloud::Ptr& source, const Cloud::Ptr& target,
                      const sightline::core::CameraModel& camera, int* iterations) {
  pcl::registration::CorrespondenceEstimationOrganizedProjection<pcl::PointNormal, pcl::PointNormal,
                                                                 float>
      association;
  association.setFocalLengths(static_cast<float>(camera.fx), static_cast<float>(camera.fy));
  association.setCameraCenters(static_cast<float>(camera.cx), static_cast<float>(camera.cy));
  association.setDepthThreshold(static_cast<float>(kMaxPairDistanceM));
  association.setInputTarget(target);
  pcl::registration::TransformationEstimationPointToPlaneLLS<pcl::PointNormal, pcl::PointNormal,
                                                             float>
      estimation;
  Eigen::Matrix4f T = Eigen::Matrix4f::Identity();
  Cloud::Ptr moved(new Cloud);
  *iterations = 0;
  for (int it = 0; it < kMaxIterations; ++it) {
    pcl::transformPointCloudWithNormals(*source, *moved, T);
    association.setInputSource(moved);
    pcl::Correspondences found, pairs;
    association.determineCorrespondences(found, kMaxPairDistanceM);
    for (const pcl::Correspondence& c : found)  // the target point must have a normal
      if (std::isfinite((*target)[c.index_match].normal_x)) pairs.push_back(c);
    *iterations = it + 1;
    if (pairs.size() < 6) break;
    Eigen::Matrix4f step;
    estimation.estimateRigidTransformation(*moved, *target, pairs, step);
    if (!step.allFinite()) break;
    T = step * T;
    const Eigen::Matrix3d R = step.block<3, 3>(0, 0).cast<double>();
    if (step.block<3, 1>(0, 3).norm() < kStopTranslationM &&
        Eigen::AngleAxisd(R).angle() < kStopRotationRad)
      break;
  }
  return T;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sightline;
  io::KeepFrameBuffersMapped();
  if (argc != 3 && !(argc == 5 && std::string(argv[3]) == "--sensor")) {
    std::fprintf(stderr,
                 "usage: sightline_peer_pcl DATASET_DIR OUT.tum [--sensor 7scenes|tum|FILE]\n"
                 "  PCL 1.13 projective point-to-plane ICP, frame to frame (bench/peers.sh)\n");
    return 2;
  }
  std::string error;
  const std::optional<io::DatasetReader> opened =
      bench::OpenDatasetArgument(argv[1], argc == 5 ? argv[4] : nullptr, &error);
  if (!opened) {
    std::fprintf(stderr, "sightline_peer_pcl: %s\n", error.c_str());
    return 1;
  }
  const io::DatasetReader& dataset = *opened;
  const core::CameraModel& camera = dataset.Sensor().camera;
  const core::NoiseModel& noise = dataset.Sensor().noise;

  Eigen::Isometry3d T_world = Eigen::Isometry3d::Identity();
  if (dataset.GroundTruth() && !dataset.GroundTruth()->empty())
    T_world = dataset.GroundTruth()->front().T_world_sensor;
  core::Trajectory estimate;
  std::vector<double> ms;
  Cloud::Ptr previous;
  int total_iterations = 0;
  for (int i = 0; i < dataset.FrameCount(); ++i) {
    const io::FrameLoadResult frame = dataset.LoadFrame(i);
    if (!frame.ok()) {
      std::fprintf(stderr, "sightline_peer_pcl: %s\n", frame.error.c_str());
      return 1;
    }
    const auto start = std::chrono::steady_clock::now();
    const core::RangeImage image = core::CorrectRange(frame.image, noise).image;
    Cloud::Ptr organized = OrganizedCloud(image, camera);
    if (previous) {
      int iterations = 0;
      const Eigen::Matrix4f T = Align(SourcePoints(*organized), previous, camera, &iterations);
      total_iterations += iterations;
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      step.matrix() = T.cast<double>();
      T_world = core::Orthonormalized(T_world * step);
    }
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                     .count());
    estimate.push_back({dataset.TimestampsS()[i], T_world});
    previous = organized;
  }
  std::ofstream out(argv[2]);
  if (out) core::WriteTum(out, estimate);
  if (!out) {
    std::fprintf(stderr, "sightline_peer_pcl: cannot write %s\n", argv[2]);
    return 1;
  }
  std::sort(ms.begin(), ms.end());
  const double median = ms.empty() ? 0 : ms[ms.size() / 2];
  const double p95 = ms.empty() ? 0 : ms[std::min(ms.size() - 1, ms.size() * 95 / 100)];
  std::printf("pcl 1.13: %d frames, %.1f mean iterations, %.1f ms/frame median, %.1f p95 -> %s\n",
              dataset.FrameCount(),
              dataset.FrameCount() > 1 ? double(total_iterations) / (dataset.FrameCount() - 1) : 0,
              median, p95, argv[2]);
  return 0;
}
