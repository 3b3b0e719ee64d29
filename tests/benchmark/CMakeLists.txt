# Benchmarks (Google Benchmark). Not part of CTest: run them by hand, see README.md here.
# Every tests/benchmark/bench_*.cpp becomes a program linking the plugin, the test support
# (random models) and, where installed, MuJoCo (a speed peer; test/benchmark-only).
find_package(benchmark REQUIRED)
file(GLOB SOMATO_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source IN LISTS SOMATO_BENCH_SOURCES)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE somato_plugin somato_test_support benchmark::benchmark)
  if(mujoco_FOUND)
    target_link_libraries(${name} PRIVATE somato_mujoco)
    target_compile_definitions(${name} PRIVATE SOMATO_HAVE_MUJOCO=1)
  endif()
  # Simbody's umbrella header dominates each benchmark's compile time: one precompiled header
  # serves them all (the tests' is built -O1; benchmarks stay -O3 like the libraries they time).
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  if(NOT somato_bench_pch)
    target_precompile_headers(${name} PRIVATE <Simbody.h> <Eigen/Core>)
    set(somato_bench_pch ${name})
  else()
    target_precompile_headers(${name} REUSE_FROM ${somato_bench_pch})
  endif()
endforeach()
