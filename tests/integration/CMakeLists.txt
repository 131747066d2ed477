# Whole-process tests of the offline `sightline` tool (real binaries, temporary folders).
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.sh)
foreach(src ${tests})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME integration.${name}
           COMMAND bash ${src} $<TARGET_FILE:sightline> ${PROJECT_SOURCE_DIR})
  set_tests_properties(integration.${name} PROPERTIES LABELS integration TIMEOUT 600)
endforeach()
