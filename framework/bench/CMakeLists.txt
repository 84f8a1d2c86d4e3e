# The bench library (receptune_bench): suites, runs, records, statistics, summaries and pictures,
# plus the design options as text and the JSON records of designs that `receptune design` shares.
# The `receptune` tool and the Python module call it; its headers are receptune/bench/*.hpp.
file(GLOB RECEPTUNE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM RECEPTUNE_BENCH_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/mpi_module.cpp)
add_library(receptune_bench SHARED ${RECEPTUNE_BENCH_SOURCES})
add_library(receptune::bench ALIAS receptune_bench)
set_target_properties(receptune_bench PROPERTIES VERSION ${PROJECT_VERSION})
target_link_libraries(receptune_bench PUBLIC framework nlohmann_json::nlohmann_json
                      PRIVATE tomlplusplus::tomlplusplus Threads::Threads)
target_compile_options(receptune_bench PRIVATE -Wall -Wextra)
receptune_direct_calls(receptune_bench)  # CMakeLists.txt
# The framework's internal headers (number_text.hpp, toml_input.hpp) are shared with the bench.
target_include_directories(receptune_bench PRIVATE ${PROJECT_SOURCE_DIR}/framework/src)

# Bench runs over MPI ranks when an MPI is installed (Debian: libopenmpi-dev). The MPI calls are
# the module receptune_bench_mpi (mpi_module.cpp), beside libreceptune.so in the build tree and
# installed (builtin_module_symbol finds it there), opened only by a bench started by an MPI
# launcher: no other process loads MPI and its libraries at start-up.
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  add_library(receptune_bench_mpi MODULE ${CMAKE_CURRENT_SOURCE_DIR}/mpi_module.cpp)
  target_link_libraries(receptune_bench_mpi PRIVATE framework MPI::MPI_CXX ${CMAKE_DL_LIBS})
  target_compile_options(receptune_bench_mpi PRIVATE -Wall -Wextra)
  set_target_properties(receptune_bench_mpi PROPERTIES
                        LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/framework INSTALL_RPATH "$ORIGIN")
  target_compile_definitions(receptune_bench PRIVATE
    RECEPTUNE_BENCH_MPI_MODULE="$<TARGET_FILE_NAME:receptune_bench_mpi>")
  add_dependencies(receptune_bench receptune_bench_mpi)
  message(STATUS "receptune bench: built with MPI (module receptune_bench_mpi)")
endif()

# receptune_version() and git_commit() (provenance.hpp) for every record: the commit is read at
# every build, the generated source rewritten only when it changes.
set(RECEPTUNE_BUILD_INFO ${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp)
add_custom_target(receptune_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${RECEPTUNE_BUILD_INFO} -DVERSION=${PROJECT_VERSION}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/build_info.cmake
  BYPRODUCTS ${RECEPTUNE_BUILD_INFO}
  COMMENT "receptune: git commit for bench records")
target_sources(receptune_bench PRIVATE ${RECEPTUNE_BUILD_INFO})
add_dependencies(receptune_bench receptune_build_info)
