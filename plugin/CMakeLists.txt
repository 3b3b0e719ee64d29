# somato::plugin -- the Simbody side: system builder, kinematics, virtual links, force elements,
# inverse dynamics and statics, simulation, the analysis pipeline. Sources: every
# plugin/src/<module>/**.cpp; public headers mirror them in include/somato/plugin/<module>/.
file(GLOB_RECURSE SOMATO_PLUGIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(somato_plugin SHARED ${SOMATO_PLUGIN_SOURCES})
add_library(somato::plugin ALIAS somato_plugin)
set_target_properties(somato_plugin PROPERTIES OUTPUT_NAME somato_plugin EXPORT_NAME plugin
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(somato_plugin PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(somato_plugin PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(somato_plugin PUBLIC somato_core SimTKsimbody SimTKmath SimTKcommon)
target_compile_options(somato_plugin PRIVATE -Wall -Wextra)
# Debian builds Simbody without NDEBUG, and some of its classes (State internals) change layout
# with NDEBUG. Every translation unit that includes Simbody's headers must match, or inline
# code from the headers corrupts states. So NDEBUG is undefined for us and for our users.
target_compile_options(somato_plugin PUBLIC -UNDEBUG)
# Simbody's umbrella header dominates every translation unit's compile time: precompile it.
target_precompile_headers(somato_plugin PRIVATE <Simbody.h> <Eigen/Core>)
# Unity build, eight sources per batch; files whose file-local helpers share names with
# another's stay on their own.
set_target_properties(somato_plugin PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
set_source_files_properties(src/dynamics/inverse_dynamics.cpp src/dynamics/statics.cpp
  src/forces/forces.cpp src/kinematics/marker_ik.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
install(TARGETS somato_plugin EXPORT somatoTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
