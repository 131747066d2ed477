# Benchmarks (docs/benchmarks.md); run them all with ./dev bench (bench/run.sh).
find_package(benchmark REQUIRED)

# Google Benchmark timings: one ICP iteration, PrepareSurface, Tracker::Track per frame.
add_executable(sightline_bench_icp bench_icp.cpp)
target_link_libraries(sightline_bench_icp PRIVATE sightline_core sightline_sim benchmark::benchmark)
sightline_warnings(sightline_bench_icp)

# The paper's speed-limit experiment (Figs. 10-13) on the simulator: prints a table.
add_executable(sightline_bench_speed speed_limits.cpp)
target_link_libraries(sightline_bench_speed PRIVATE sightline_core sightline_sim)
sightline_warnings(sightline_bench_speed)

# Writes the 640x480 ICP pair as PLY point clouds for the Open3D comparison (peer_open3d.py).
add_executable(sightline_bench_export export_frames.cpp)
target_link_libraries(sightline_bench_export PRIVATE sightline_core sightline_sim)
sightline_warnings(sightline_bench_export)

# Writes a dataset's range-corrected frames as points for the Open3D peer (bench/peers.sh).
add_executable(sightline_bench_points export_points.cpp)
target_link_libraries(sightline_bench_points PRIVATE sightline_core sightline_io)
sightline_warnings(sightline_bench_points)

# How well two frames agree under each trajectory's relative pose (bench/peers.sh: at the
# 7-Scenes reference's jumps).
add_executable(sightline_bench_pair_fit pair_fit.cpp)
target_link_libraries(sightline_bench_pair_fit PRIVATE sightline_core sightline_io)
sightline_warnings(sightline_bench_pair_fit)

# The service under load: a real sightline-server fed by N paced simulated agents over gRPC.
add_executable(sightline_bench_service service_load.cpp)
target_link_libraries(sightline_bench_service PRIVATE sightline_wire sightline_sim)
target_compile_definitions(sightline_bench_service PRIVATE
                           SIGHTLINE_SERVER_BINARY="$<TARGET_FILE:sightline-server>")
add_dependencies(sightline_bench_service sightline-server)
sightline_warnings(sightline_bench_service)

# The PCL peer for bench/peers.sh (projective point-to-plane ICP from PCL 1.13 parts), built when
# Debian's libpcl-dev is installed. PCL's CMake config is broken on Debian 12 (VTK/MPI), so its
# headers and libraries are used directly; no -march=native here (PCL is built without it, and
# mixing the two crashes in Eigen).
find_path(SIGHTLINE_PCL_INCLUDE_DIR pcl/registration/correspondence_estimation_organized_projection.h
          PATH_SUFFIXES pcl-1.13)
find_library(SIGHTLINE_PCL_REGISTRATION pcl_registration)
find_library(SIGHTLINE_PCL_FEATURES pcl_features)
find_library(SIGHTLINE_PCL_SEARCH pcl_search)
find_library(SIGHTLINE_PCL_KDTREE pcl_kdtree)
find_library(SIGHTLINE_PCL_COMMON pcl_common)
if(SIGHTLINE_PCL_INCLUDE_DIR AND SIGHTLINE_PCL_REGISTRATION AND SIGHTLINE_PCL_FEATURES
   AND SIGHTLINE_PCL_SEARCH AND SIGHTLINE_PCL_KDTREE AND SIGHTLINE_PCL_COMMON)
  add_executable(sightline_peer_pcl peer_pcl.cpp)
  target_include_directories(sightline_peer_pcl SYSTEM PRIVATE ${SIGHTLINE_PCL_INCLUDE_DIR})
  target_link_libraries(sightline_peer_pcl PRIVATE sightline_core sightline_io
    ${SIGHTLINE_PCL_REGISTRATION} ${SIGHTLINE_PCL_FEATURES} ${SIGHTLINE_PCL_SEARCH}
    ${SIGHTLINE_PCL_KDTREE} ${SIGHTLINE_PCL_COMMON})
  sightline_warnings(sightline_peer_pcl)
else()
  message(STATUS "libpcl-dev not found: sightline_peer_pcl (bench/peers.sh's PCL peer) not built")
endif()

if(SIGHTLINE_BUILD_TESTS)
  add_test(NAME bench.export_points
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_export_points.sh
                   $<TARGET_FILE:sightline_bench_points> $<TARGET_FILE:sightline> ${PROJECT_SOURCE_DIR})
  set_tests_properties(bench.export_points PROPERTIES LABELS integration TIMEOUT 300)
  add_test(NAME bench.peer_open3d_fusion
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_peer_open3d_fusion.sh
                   $<TARGET_FILE:sightline> ${PROJECT_SOURCE_DIR})
  set_tests_properties(bench.peer_open3d_fusion PROPERTIES LABELS integration TIMEOUT 300)
  add_test(NAME bench.reference_steps
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_reference_steps.sh
                   $<TARGET_FILE:sightline> ${PROJECT_SOURCE_DIR})
  set_tests_properties(bench.reference_steps PROPERTIES LABELS integration TIMEOUT 60)
  add_test(NAME bench.pair_fit
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_pair_fit.sh
                   $<TARGET_FILE:sightline_bench_pair_fit> $<TARGET_FILE:sightline>)
  set_tests_properties(bench.pair_fit PROPERTIES LABELS integration TIMEOUT 60)
  add_test(NAME bench.speed_limits
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_speed_limits.sh
                   $<TARGET_FILE:sightline_bench_speed>)
  set_tests_properties(bench.speed_limits PROPERTIES LABELS integration TIMEOUT 300)
  add_test(NAME bench.restart
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_restart.sh
                   $<TARGET_FILE:sightline> ${PROJECT_SOURCE_DIR})
  set_tests_properties(bench.restart PROPERTIES LABELS integration TIMEOUT 120)
endif()

# What a session's fused surface costs to keep: SurfaceExtractor::Update every N frames of a
# dataset tracked as a server session tracks it.
add_executable(sightline_bench_surface surface_refresh.cpp)
target_link_libraries(sightline_bench_surface PRIVATE sightline_core sightline_io)
target_include_directories(sightline_bench_surface PRIVATE ${PROJECT_SOURCE_DIR})
sightline_warnings(sightline_bench_surface)
