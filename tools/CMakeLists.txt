# The `somato` command-line program: thin subcommands over core and plugin. Everything but main()
# (somato.cpp) is the static library somato_cli, so tests can reach the program's own helpers
# (argument parsing, the picture canvas) without a process.
file(GLOB_RECURSE SOMATO_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM SOMATO_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/somato.cpp)
add_library(somato_cli STATIC ${SOMATO_CLI_SOURCES})
target_include_directories(somato_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(somato_cli PUBLIC somato_plugin)
target_compile_options(somato_cli PRIVATE -Wall -Wextra)
set_target_properties(somato_cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)

add_executable(somato somato.cpp)
target_link_libraries(somato PRIVATE somato_cli)
target_compile_options(somato PRIVATE -Wall -Wextra)
set_target_properties(somato PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
install(TARGETS somato EXPORT somatoTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
