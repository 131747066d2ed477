# sightline_client: what C++ clients of the service share: the channel to a server, call
# deadlines, one-line error text, and the pure conversions of query results to files and text.
file(GLOB SIGHTLINE_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(sightline_client ${SIGHTLINE_CLIENT_SOURCES})
add_library(sightline::client ALIAS sightline_client)
target_link_libraries(sightline_client PUBLIC sightline_wire)
target_include_directories(sightline_client PUBLIC ${PROJECT_SOURCE_DIR})
sightline_warnings(sightline_client)
