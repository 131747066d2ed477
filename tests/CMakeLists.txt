find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(unit)
if(NOT SIGHTLINE_CORE_ONLY)
  add_subdirectory(integration)
  add_subdirectory(fault)
endif()

# Formatting is part of the build's contract (STYLE §9): every C++ file as .clang-format says.
find_program(SIGHTLINE_CLANG_FORMAT clang-format)
if(SIGHTLINE_CLANG_FORMAT AND NOT SIGHTLINE_CORE_ONLY)
  file(GLOB_RECURSE SIGHTLINE_FORMATTED_SOURCES CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/core/*.cpp ${PROJECT_SOURCE_DIR}/core/*.hpp
       ${PROJECT_SOURCE_DIR}/io/*.cpp ${PROJECT_SOURCE_DIR}/io/*.hpp
       ${PROJECT_SOURCE_DIR}/clients/*.cpp ${PROJECT_SOURCE_DIR}/clients/*.hpp
       ${PROJECT_SOURCE_DIR}/proto/*.cpp ${PROJECT_SOURCE_DIR}/proto/*.hpp
       ${PROJECT_SOURCE_DIR}/server/*.cpp ${PROJECT_SOURCE_DIR}/server/*.hpp
       ${PROJECT_SOURCE_DIR}/robot_agent/*.cpp ${PROJECT_SOURCE_DIR}/robot_agent/*.hpp
       ${PROJECT_SOURCE_DIR}/tests/*.cpp ${PROJECT_SOURCE_DIR}/bench/*.cpp
       ${PROJECT_SOURCE_DIR}/bench/*.hpp
       ${PROJECT_SOURCE_DIR}/fuzz/*.cpp ${PROJECT_SOURCE_DIR}/fuzz/*.hpp)
  add_test(NAME format.clang_format
           COMMAND ${SIGHTLINE_CLANG_FORMAT} --dry-run --Werror ${SIGHTLINE_FORMATTED_SOURCES})
  set_tests_properties(format.clang_format PROPERTIES LABELS format)
endif()
