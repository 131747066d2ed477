# sightline_io: files in and out of the core (PNG, dataset folders, sensor/noise JSON).
find_package(PNG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
file(GLOB SIGHTLINE_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sightline_io ${SIGHTLINE_IO_SOURCES})
add_library(sightline::io ALIAS sightline_io)
target_link_libraries(sightline_io PUBLIC sightline_core PRIVATE PNG::PNG nlohmann_json::nlohmann_json)
sightline_warnings(sightline_io)
