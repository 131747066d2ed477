# The `sightline` command: offline tools (track, simulate, evaluate, calibrate) and the service
# commands (sessions, trajectory, mesh, pose, watch) through sightline_client.
file(GLOB SIGHTLINE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(sightline ${SIGHTLINE_CLI_SOURCES})
target_link_libraries(sightline PRIVATE sightline_core sightline_sim sightline_io sightline_client)
sightline_warnings(sightline)
