# The `receptune` command-line tool: one source per sub-command (cmd_*.cpp), registered in a table.
# It parses and prints; the bench (and the design records it shares with `design`) is the
# receptune_bench library (framework/bench).
file(GLOB RECEPTUNE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(receptune ${RECEPTUNE_CLI_SOURCES})
target_link_libraries(receptune PRIVATE framework receptune_bench builtin_controllers builtin_optimizers
                      nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus Threads::Threads)
target_compile_options(receptune PRIVATE -Wall -Wextra)
# The framework's internal headers (number_text.hpp, toml_input.hpp) are shared with the CLI.
target_include_directories(receptune PRIVATE ${PROJECT_SOURCE_DIR}/framework/src)
set_target_properties(receptune PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
