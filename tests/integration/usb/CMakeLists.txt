# The real libusb transport against a programmable emulated DP200 (umockdev's C API answers the
# usbfs ioctls in process; docs/dp200-usb.md). Runs under umockdev-wrapper (LD_PRELOAD of
# libumockdev-preload); ./dev installs umockdev, so this test is never skipped.
find_package(PkgConfig REQUIRED)
pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0 glib-2.0 gobject-2.0)
find_program(SIGHTLINE_UMOCKDEV_WRAPPER umockdev-wrapper REQUIRED)
add_executable(integration_test_dp200_umockdev test_dp200_umockdev.cpp)
target_link_libraries(integration_test_dp200_umockdev PRIVATE sightline_agent_lib
                      PkgConfig::UMOCKDEV GTest::gtest_main)
sightline_warnings(integration_test_dp200_umockdev)
add_test(NAME integration.dp200_umockdev
         COMMAND ${SIGHTLINE_UMOCKDEV_WRAPPER} $<TARGET_FILE:integration_test_dp200_umockdev>)
set_tests_properties(integration.dp200_umockdev PROPERTIES LABELS "integration;usb" TIMEOUT 300
                     RUN_SERIAL TRUE)  # paced at 30 frames/s: keep the machine to itself

# The emulated sensor as a wrapper process, for the agent end to end
# (tests/integration/test_dp200_agent_server.sh).
add_executable(dp200_emulator dp200_emulator.cpp)
target_link_libraries(dp200_emulator PRIVATE sightline_agent_lib PkgConfig::UMOCKDEV)
sightline_warnings(dp200_emulator)
