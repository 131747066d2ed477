cmake_minimum_required(VERSION 3.25)
project(sightline VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SIGHTLINE_CORE_ONLY "Build only the pure core and its tests (no I/O libraries)" OFF)
option(SIGHTLINE_WERROR "Treat warnings as errors" OFF)
option(SIGHTLINE_BUILD_TESTS "Build the tests" ON)
option(SIGHTLINE_BUILD_BENCH "Build the benchmarks" ON)
option(SIGHTLINE_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; instruments everything)" OFF)

include(cmake/SightlineWarnings.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

if(SIGHTLINE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR SIGHTLINE_CORE_ONLY)
    message(FATAL_ERROR "SIGHTLINE_FUZZ needs clang (CXX=clang++-14) and SIGHTLINE_CORE_ONLY=OFF")
  endif()
  # Coverage feedback and sanitizers in every library the targets link; UB aborts.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(core)
if(NOT SIGHTLINE_CORE_ONLY)
  add_subdirectory(io)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(robot_agent)
  add_subdirectory(clients)
endif()

if(SIGHTLINE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SIGHTLINE_BUILD_BENCH AND NOT SIGHTLINE_CORE_ONLY)
  add_subdirectory(bench)
endif()
if(SIGHTLINE_FUZZ)
  add_subdirectory(fuzz)
endif()
