# One test executable per module: tests/unit/<module>/test_*.cpp. Core and sim tests link only
# the pure libraries, so the core is proven to build and pass with no I/O library in sight.
add_library(sightline_test_support INTERFACE)
target_include_directories(sightline_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(sightline_test_support INTERFACE
  SIGHTLINE_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  SIGHTLINE_SHARED_TOOLS_DIR="${PROJECT_SOURCE_DIR}/../shared/tools")

function(sightline_unit_tests module)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/test_*.cpp)
  foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    set(target ${module}_${name})
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE ${ARGN} sightline_test_support GTest::gtest_main)
    sightline_warnings(${target})
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${module})
  endforeach()
endfunction()

sightline_unit_tests(core sightline_core sightline_sim)
if(NOT SIGHTLINE_CORE_ONLY)
  sightline_unit_tests(io sightline_io sightline_core)
  sightline_unit_tests(wire sightline_wire sightline_sim)
  if(TARGET sightline_server_lib)
    sightline_unit_tests(server sightline_server_lib sightline_wire sightline_sim)
  endif()
  if(TARGET sightline_agent_lib)
    sightline_unit_tests(agent sightline_agent_lib sightline_wire sightline_sim)
  endif()
  if(TARGET sightline_client)
    sightline_unit_tests(client sightline_client)
  endif()
endif()
