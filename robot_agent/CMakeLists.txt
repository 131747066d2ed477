# sightline-agent: frame sources (sim, replay, usb/ the DP200 over libusb), the filter pipeline,
# the durable spool and the uplink.
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
file(GLOB SIGHTLINE_AGENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/usb/*.cpp)
list(FILTER SIGHTLINE_AGENT_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(sightline_agent_lib ${SIGHTLINE_AGENT_SOURCES})
target_link_libraries(sightline_agent_lib PUBLIC sightline_wire sightline_io sightline_sim
                      PkgConfig::LIBUSB Threads::Threads)
sightline_warnings(sightline_agent_lib)
add_executable(sightline-agent main.cpp)
target_link_libraries(sightline-agent PRIVATE sightline_agent_lib)
sightline_warnings(sightline-agent)
