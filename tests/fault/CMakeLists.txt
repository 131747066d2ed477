# Fault tests (docs/reliability-tests.md): the power-loss VFS against the server's storage layer,
# and the whole-process fault scripts (kill -9, disk full, link loss, SIGTERM, subscribers), each
# with its negative control. `./dev soak` runs the longer variants (SIGHTLINE_SOAK=1).
add_executable(fault_power_loss power_loss.cpp crash_vfs.cpp)
target_link_libraries(fault_power_loss PRIVATE sightline_server_lib)
target_include_directories(fault_power_loss PRIVATE ${PROJECT_SOURCE_DIR})
sightline_warnings(fault_power_loss)
foreach(sync FULL NORMAL)
  add_test(NAME fault.power_loss_${sync}
           COMMAND fault_power_loss --synchronous ${sync} --dir ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fault.power_loss_${sync} PROPERTIES LABELS fault TIMEOUT 300)
endforeach()

file(GLOB fault_scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.sh)
foreach(src ${fault_scripts})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME fault.${name} COMMAND bash ${src} ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(fault.${name} PROPERTIES LABELS fault TIMEOUT 900 RUN_SERIAL TRUE
                                                SKIP_RETURN_CODE 77)
endforeach()
