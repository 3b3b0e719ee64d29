# Unit tests: GoogleTest through CTest. The folders mirror the library's modules; each area is one
# test program (fewer links; two precompiled headers in all: core's, and the plugin tests' that the
# others reuse; unity builds), and every TEST is its own CTest test.
#
#   core/<module>/     -> somato_core_tests         links somato::core only (no Simbody)
#   plugin/<module>/   -> somato_plugin_tests       the Simbody side
#   plugin/oracle/     -> somato_oracle_tests       MuJoCo as an independent oracle (test-only)
#   integration/       -> somato_integration_tests  core's solvers on problems built through Simbody
#   models/            -> somato_model_tests        the shipped models
#   tools/             -> somato_tool_tests         the command-line program: end to end, and its helpers
#
# New test files are picked up automatically (CMake re-runs on a changed glob). A test file keeps its
# helpers and tests in a namespace named after it (test_foo.cpp: namespace foo_test), because the
# unity build compiles several files as one translation unit.
find_package(GTest REQUIRED)
include(GoogleTest)

# Tests find the repository and ../shared/data through these definitions.
set(SOMATO_TEST_DEFS
  SOMATO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SOMATO_BINARY_DIR="${PROJECT_BINARY_DIR}")

add_library(somato_test_support STATIC support/test_support.cpp support/random_model.cpp
            support/json_reader.cpp support/png_reader.cpp support/hanging_model.cpp
            support/custom_joint_model.cpp support/wrap_leg_model.cpp)
target_include_directories(somato_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(somato_test_support PUBLIC somato_core GTest::gtest tinyxml2::tinyxml2)
target_compile_definitions(somato_test_support PUBLIC ${SOMATO_TEST_DEFS})

set(SOMATO_TEST_UNITY_BATCH 8 CACHE STRING "Test sources per unity-build translation unit")

# somato_add_tests(<name> GLOBS <globs...> [EXCLUDE <regex>] [LIBS <libs...>]
#                  [PCH <headers...> | PCH_FROM <test program with the same flags>])
function(somato_add_tests name)
  cmake_parse_arguments(T "" "EXCLUDE;PCH_FROM" "GLOBS;LIBS;PCH" ${ARGN})
  set(globs)
  foreach(g IN LISTS T_GLOBS)
    list(APPEND globs ${CMAKE_CURRENT_SOURCE_DIR}/${g})
  endforeach()
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${globs})
  if(T_EXCLUDE)
    list(FILTER sources EXCLUDE REGEX "${T_EXCLUDE}")
  endif()
  list(SORT sources)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE somato_test_support GTest::gtest_main ${T_LIBS})
  # -O1: the test code is glue around the libraries (built -O3); -O1 compiles it ~30 % faster
  # than -O3 and the suite runs as fast (the heavy numerics are in the libraries).
  target_compile_options(${name} PRIVATE -Wall -Wextra $<$<CONFIG:Release>:-O1>)
  # Unity build: the sources are compiled SOMATO_TEST_UNITY_BATCH at a time, which shares the
  # instantiation of the common templates (gtest, Eigen, Simbody). Each test file keeps its helpers
  # in a namespace of its own (<file>_test), so no two files' helpers can meet.
  set_target_properties(${name} PROPERTIES UNITY_BUILD ON
    UNITY_BUILD_BATCH_SIZE ${SOMATO_TEST_UNITY_BATCH})
  if(T_PCH_FROM)
    target_precompile_headers(${name} REUSE_FROM ${T_PCH_FROM})
  else()
    target_precompile_headers(${name} PRIVATE <gtest/gtest.h> <Eigen/Core> ${T_PCH})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  if(EXISTS ${CMAKE_SOURCE_DIR}/tools/CMakeLists.txt)
    add_dependencies(${name} somato)  # tests may run the command-line program
  endif()
endfunction()

# test_virtual_links.cpp replaces the global operator new (it counts allocations): it stays a
# translation unit of its own, so no other file's code is compiled against the replacement.
set_source_files_properties(plugin/virtual_links/test_virtual_links.cpp PROPERTIES
  SKIP_UNITY_BUILD_INCLUSION ON)

somato_add_tests(somato_core_tests GLOBS core/test_*.cpp)
somato_add_tests(somato_plugin_tests GLOBS plugin/test_*.cpp EXCLUDE "/plugin/oracle/" LIBS somato_plugin PCH <Simbody.h>)
# Same flags as the plugin tests: their precompiled header serves the other test programs as
# well, and the benchmarks (tests/benchmark/CMakeLists.txt).
if(mujoco_FOUND)
  somato_add_tests(somato_oracle_tests GLOBS plugin/oracle/test_*.cpp
    LIBS somato_plugin somato_mujoco PCH_FROM somato_plugin_tests)
else()
  message(WARNING "MuJoCo (libmujoco-dev) not found: the oracle tests are not built")
endif()
somato_add_tests(somato_integration_tests GLOBS integration/test_*.cpp
  LIBS somato_plugin PCH_FROM somato_plugin_tests)
somato_add_tests(somato_model_tests GLOBS models/test_*.cpp LIBS somato_plugin
  PCH_FROM somato_plugin_tests)
somato_add_tests(somato_tool_tests GLOBS tools/test_*.cpp LIBS somato_cli tinyxml2::tinyxml2
  PCH_FROM somato_plugin_tests)
