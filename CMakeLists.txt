cmake_minimum_required(VERSION 3.20)
project(receptune VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(RECEPTUNE_BUILD_TESTS "Build the test suite" ON)
option(RECEPTUNE_BUILD_BENCHMARKS "Build Google Benchmark targets" ON)
option(RECEPTUNE_BUILD_PYTHON "Build the receptune Python module when Python 3 and pybind11 are found (docs/python.md)" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost REQUIRED)
find_package(NLopt REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(nlohmann_json REQUIRED)
find_package(tomlplusplus QUIET)
find_package(Threads REQUIRED)

# The framework: a shared library so that the registries are one instance shared by the
# executable, the built-in plugins and out-of-tree plugins loaded at run time.
add_subdirectory(framework)
# Built-in controller and optimizer plugins: OBJECT libraries, so that every self-registering
# translation unit is linked (a static archive would drop them).
add_subdirectory(controllers)
add_subdirectory(optimizers)
# The bench library (suites, runs, records, statistics; framework/bench), then the tool.
add_subdirectory(framework/bench)
add_subdirectory(framework/cli)

if(RECEPTUNE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RECEPTUNE_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(RECEPTUNE_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# Install: library, public headers, CLI and the CMake package for out-of-tree plugins.
include(cmake/receptuneInstall.cmake)
