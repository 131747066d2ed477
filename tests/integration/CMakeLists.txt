# Whole-process tests of the offline `sightline` tool (real binaries, temporary folders).
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.sh)
foreach(src ${tests})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME integration.${name}
           COMMAND bash ${src} $<TARGET_FILE:sightline> ${PROJECT_SOURCE_DIR})
  # Exit 77: skipped (real data absent), reported as such rather than as a pass.
  set_tests_properties(integration.${name} PROPERTIES LABELS integration TIMEOUT 600
                       SKIP_RETURN_CODE 77)
endforeach()

# Service tests in C++: a real sightline-server process on loopback, driven over gRPC.
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)  # the server's /metrics
file(GLOB service_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${service_tests})
  get_filename_component(name ${src} NAME_WE)
  add_executable(integration_${name} ${src})
  target_link_libraries(integration_${name} PRIVATE sightline_wire sightline_sim SQLite::SQLite3
                        PkgConfig::CPP_HTTPLIB GTest::gtest_main)
  target_compile_definitions(integration_${name} PRIVATE
                             SIGHTLINE_SERVER_BINARY="$<TARGET_FILE:sightline-server>"
                             SIGHTLINE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(integration_${name} sightline-server)
  sightline_warnings(integration_${name})
  gtest_discover_tests(integration_${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS integration TIMEOUT 300)
endforeach()

# The DP200 USB driver's libusb transport against an emulated device (umockdev).
add_subdirectory(usb)
