# Unit tests: GoogleTest through CTest, one test file per source file.
find_package(GTest REQUIRED)
include(GoogleTest)

# Tests find the repository and ../shared/data through these definitions.
set(SOMATO_TEST_DEFS
  SOMATO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SOMATO_BINARY_DIR="${PROJECT_BINARY_DIR}")

add_library(somato_test_support STATIC support/test_support.cpp support/random_model.cpp
            support/hanging_model.cpp)
target_include_directories(somato_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(somato_test_support PUBLIC somato_core GTest::gtest tinyxml2::tinyxml2)
target_compile_definitions(somato_test_support PUBLIC ${SOMATO_TEST_DEFS})

# somato_add_test(<name> <source> <libs...>)
function(somato_add_test name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE somato_test_support GTest::gtest_main ${ARGN})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

# One test program per test file: tests/<area>/test_<source>.cpp tests <area>/.../<source>.cpp.
# New test files are picked up automatically (re-run CMake). Every test links the plugin (and
# so core) but those in SOMATO_CORE_ONLY_TESTS, which link core alone; tests named *mujoco*
# also link MuJoCo, the test-only oracle.
set(SOMATO_CORE_ONLY_TESTS test_path_law test_wire_kinematics)
file(GLOB SOMATO_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/core/test_*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/plugin/test_*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/models/test_*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_*.cpp)
list(SORT SOMATO_TEST_SOURCES)
foreach(source IN LISTS SOMATO_TEST_SOURCES)
  get_filename_component(name ${source} NAME_WE)
  if(name IN_LIST SOMATO_CORE_ONLY_TESTS)
    somato_add_test(${name} ${source})
  elseif(name MATCHES "mujoco")
    if(mujoco_FOUND)
      somato_add_test(${name} ${source} somato_plugin somato_mujoco)
    else()
      message(WARNING "MuJoCo (libmujoco-dev) not found: ${name} is not built")
    endif()
  else()
    somato_add_test(${name} ${source} somato_plugin)
  endif()
  if(EXISTS ${CMAKE_SOURCE_DIR}/tools/CMakeLists.txt)
    add_dependencies(${name} somato)  # tests may run the command-line program
  endif()
endforeach()
