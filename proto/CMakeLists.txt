# sightline_proto: the v1 wire contract, generated C++ messages and gRPC stubs.
# sightline_wire: what both ends of the wire share (frame codec, CRC-32C, proto <-> core).
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

file(GLOB SIGHTLINE_PROTOS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sightline/v1/*.proto)
add_library(sightline_proto ${SIGHTLINE_PROTOS})
target_link_libraries(sightline_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set(SIGHTLINE_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${SIGHTLINE_PROTO_OUT})
target_include_directories(sightline_proto PUBLIC ${SIGHTLINE_PROTO_OUT})
protobuf_generate(TARGET sightline_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${SIGHTLINE_PROTO_OUT})
protobuf_generate(TARGET sightline_proto LANGUAGE grpc
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${SIGHTLINE_PROTO_OUT})

file(GLOB SIGHTLINE_WIRE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/wire/*.cpp)
add_library(sightline_wire ${SIGHTLINE_WIRE_SOURCES})
target_link_libraries(sightline_wire PUBLIC sightline_proto sightline_core PRIVATE PkgConfig::ZSTD)
target_include_directories(sightline_wire PUBLIC ${PROJECT_SOURCE_DIR})
sightline_warnings(sightline_wire)
