# The `receptune` command-line tool: one source per sub-command (cmd_*.cpp), registered in a table.
file(GLOB RECEPTUNE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(receptune ${RECEPTUNE_CLI_SOURCES})
target_link_libraries(receptune PRIVATE framework builtin_controllers builtin_optimizers nlohmann_json::nlohmann_json
                      tomlplusplus::tomlplusplus Threads::Threads)
target_compile_options(receptune PRIVATE -Wall -Wextra)
# The framework's internal headers (number_text.hpp, toml_input.hpp) are shared with the CLI.
target_include_directories(receptune PRIVATE ${PROJECT_SOURCE_DIR}/framework/src)
set_target_properties(receptune PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# `receptune bench` over MPI ranks when an MPI is installed (Debian: libopenmpi-dev).
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  target_compile_definitions(receptune PRIVATE RECEPTUNE_HAVE_MPI)
  target_link_libraries(receptune PRIVATE MPI::MPI_CXX)
  message(STATUS "receptune bench: built with MPI")
endif()
