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

# The service under load: a real sightline-server fed by N paced simulated agents over gRPC.
add_executable(sightline_bench_service service_load.cpp)
target_link_libraries(sightline_bench_service PRIVATE sightline_wire sightline_sim)
target_compile_definitions(sightline_bench_service PRIVATE
                           SIGHTLINE_SERVER_BINARY="$<TARGET_FILE:sightline-server>")
add_dependencies(sightline_bench_service sightline-server)
sightline_warnings(sightline_bench_service)
