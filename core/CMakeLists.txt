# sightline_core: the science, pure C++20 + Eigen. No files, sockets, USB, protobuf, SQLite,
# logging or globals (ARCHITECTURE §2).
file(GLOB SIGHTLINE_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sightline_core ${SIGHTLINE_CORE_SOURCES})
add_library(sightline::core ALIAS sightline_core)
target_include_directories(sightline_core PUBLIC ${PROJECT_SOURCE_DIR})
find_package(Threads REQUIRED)  # Tracker::FuseInBackground (std::async)
target_link_libraries(sightline_core PUBLIC Eigen3::Eigen Threads::Threads)
# No errno from sqrt and no floating-point traps (nothing in the core reads either): GCC may then
# turn the per-pixel selects into vector code. Results are unchanged (IEEE arithmetic as before).
target_compile_options(sightline_core PRIVATE -fno-math-errno -fno-trapping-math)
sightline_warnings(sightline_core)

# sightline_sim: the DP200 simulator (scene ray-caster + sensor model), also pure.
file(GLOB SIGHTLINE_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sim/*.cpp)
add_library(sightline_sim ${SIGHTLINE_SIM_SOURCES})
add_library(sightline::sim ALIAS sightline_sim)
target_link_libraries(sightline_sim PUBLIC sightline_core)
sightline_warnings(sightline_sim)
