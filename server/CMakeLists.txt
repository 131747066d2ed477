# sightline-server: gRPC services, session workers, pose hub, SQLite storage.
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED)  # libcrypto: token hashes and secrets (server/auth.cpp)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)  # the HTTP gateway
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)  # map snapshots
find_package(nlohmann_json 3 REQUIRED)
file(GLOB SIGHTLINE_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SIGHTLINE_SERVER_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(sightline_server_lib ${SIGHTLINE_SERVER_SOURCES})
target_link_libraries(sightline_server_lib PUBLIC sightline_wire sightline_core SQLite::SQLite3
                      OpenSSL::Crypto Threads::Threads
                      PRIVATE PkgConfig::CPP_HTTPLIB PkgConfig::ZSTD nlohmann_json::nlohmann_json)
sightline_warnings(sightline_server_lib)
add_executable(sightline-server main.cpp)
target_link_libraries(sightline-server PRIVATE sightline_server_lib)
sightline_warnings(sightline-server)
