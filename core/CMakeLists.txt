# somato::core -- model description, file I/O and optimisation on Eigen. No Simbody here.
# Sources: every core/src/<module>/**.cpp (new files are picked up when CMake re-runs); public
# headers mirror them in include/somato/core/<module>/, private headers sit beside the sources.
file(GLOB_RECURSE SOMATO_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(somato_core SHARED ${SOMATO_CORE_SOURCES})
add_library(somato::core ALIAS somato_core)
set_target_properties(somato_core PROPERTIES OUTPUT_NAME somato_core EXPORT_NAME core
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(somato_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(somato_core PUBLIC Eigen3::Eigen
  PRIVATE tinyxml2::tinyxml2 PkgConfig::IPOPT NLopt::nlopt ${GLPK_LIBRARY})
target_include_directories(somato_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${GLPK_INCLUDE_DIR})
target_compile_options(somato_core PRIVATE -Wall -Wextra)
# Unity build: the sources are compiled eight at a time (Eigen's templates instantiated once
# per batch). A file whose file-local helpers share names with another's stays on its own.
set_target_properties(somato_core PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
set_source_files_properties(src/motion/c3d.cpp src/motion/kick_motion.cpp
  PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
install(TARGETS somato_core EXPORT somatoTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
