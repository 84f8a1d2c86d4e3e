# The `receptune` command-line tool: one source per sub-command (cmd_*.cpp), registered in a table.
file(GLOB RECEPTUNE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(receptune ${RECEPTUNE_CLI_SOURCES})
target_link_libraries(receptune PRIVATE framework builtin_controllers builtin_optimizers nlohmann_json::nlohmann_json)
target_compile_options(receptune PRIVATE -Wall -Wextra)
set_target_properties(receptune PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
