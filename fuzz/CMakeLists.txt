# libFuzzer targets (docs/fuzzing.md): one per file, fuzz_<name>.cpp. Built only with clang and
# SIGHTLINE_FUZZ=ON, which also instruments every library they link (top-level CMakeLists.txt).
# fuzz/run.sh runs them; make_corpus writes the seed corpus under fuzz/corpus/.
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)  # the map snapshot codec

find_package(SQLite3 REQUIRED)  # fuzz_session runs the session on the real store
find_package(Threads REQUIRED)

# The few app sources the targets exercise, compiled here so that a fuzz build does not compile
# the whole server and agent (their gRPC services and USB driver are not fuzzed here).
set(server_dir ${PROJECT_SOURCE_DIR}/server)
add_library(sightline_fuzz_app STATIC ${server_dir}/request_checks.cpp
            ${server_dir}/map_snapshot_codec.cpp ${server_dir}/session.cpp ${server_dir}/store.cpp
            ${server_dir}/sqlite_db.cpp ${server_dir}/schema.cpp ${server_dir}/gap_repair.cpp
            ${server_dir}/surface_chunks.cpp ${server_dir}/tenant_quota.cpp
            ${server_dir}/pose_hub.cpp ${server_dir}/motion_state_codec.cpp
            ${PROJECT_SOURCE_DIR}/robot_agent/spool.cpp
            ${PROJECT_SOURCE_DIR}/robot_agent/spool_record.cpp)
target_link_libraries(sightline_fuzz_app PUBLIC sightline_wire sightline_io SQLite::SQLite3
                      Threads::Threads PRIVATE PkgConfig::ZSTD)
sightline_warnings(sightline_fuzz_app)

set(SIGHTLINE_FUZZ_TARGETS)
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${fuzz_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE sightline_fuzz_app ZLIB::ZLIB)
  sightline_warnings(${name})
  list(APPEND SIGHTLINE_FUZZ_TARGETS ${name})
endforeach()

add_executable(make_corpus make_corpus.cpp)
target_link_libraries(make_corpus PRIVATE sightline_fuzz_app)
sightline_warnings(make_corpus)

add_custom_target(fuzz_all DEPENDS ${SIGHTLINE_FUZZ_TARGETS} make_corpus)
