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

# Sanitizers (.ci/sanitize builds with this in a separate build folder and runs the suite).
option(RECEPTUNE_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# libFuzzer targets for the problem-file loader and the FRF CSV reader (clang only; fuzz/README.md).
option(RECEPTUNE_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
if(RECEPTUNE_SANITIZE OR RECEPTUNE_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Eigen frees with the allocator it believes allocated: under __SANITIZE_ADDRESS__ it switches to
  # its hand-made aligned malloc, while uninstrumented code (libpagmo, a plugin built without the
  # sanitizer) keeps glibc's malloc, so a matrix crossing that boundary is freed with the wrong
  # function. ASan's malloc is 16-byte aligned on x86-64 like glibc's, which is all Eigen needs
  # without AVX flags: tell every translation unit so, and all of them use plain malloc.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(RECEPTUNE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RECEPTUNE_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost REQUIRED)
find_package(NLopt REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(nlohmann_json REQUIRED)
find_package(tomlplusplus QUIET)
find_package(Threads REQUIRED)
# LAPACK (dstemr): the modes of tridiagonal plants (framework/src/modal_form.cpp). Linked into
# libreceptune from the position-independent static archives when the system has them (Debian's
# liblapack-dev: liblapack_pic.a, libblas.a): only dstemr and the routines it calls are taken, as
# hidden symbols, and no process loads liblapack.so, libblas.so and the Fortran run-time at
# start-up (2-5 ms on a small VM, every command). Otherwise the shared LAPACK is linked.
find_library(RECEPTUNE_LAPACK_PIC NAMES liblapack_pic.a)
find_library(RECEPTUNE_BLAS_STATIC NAMES libblas.a)
if(NOT RECEPTUNE_LAPACK_PIC OR NOT RECEPTUNE_BLAS_STATIC)
  find_package(LAPACK REQUIRED)
endif()

# Calls inside receptune's shared libraries go straight to their own functions instead of through
# the PLT, and the compiler may inline them within a file: nothing interposes receptune's
# functions (a plugin registers implementations, it replaces none). The gate's per-evaluation path
# is a chain of such calls (benchmarks/bench_gate.cpp), and start-up resolves fewer symbols. Data
# keeps its default binding, so the registries below stay one instance for all.
include(CheckCXXCompilerFlag)
include(CheckLinkerFlag)
check_cxx_compiler_flag(-fno-semantic-interposition RECEPTUNE_HAVE_NO_SEMANTIC_INTERPOSITION)
check_linker_flag(CXX "LINKER:-Bsymbolic-functions" RECEPTUNE_HAVE_BSYMBOLIC_FUNCTIONS)
function(receptune_direct_calls target)
  if(RECEPTUNE_HAVE_NO_SEMANTIC_INTERPOSITION)
    target_compile_options(${target} PRIVATE -fno-semantic-interposition)
  endif()
  if(RECEPTUNE_HAVE_BSYMBOLIC_FUNCTIONS)
    target_link_options(${target} PRIVATE "LINKER:-Bsymbolic-functions")
  endif()
endfunction()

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
if(RECEPTUNE_FUZZ)
  add_subdirectory(fuzz)
endif()

# Install: library, public headers, CLI and the CMake package for out-of-tree plugins.
include(cmake/receptuneInstall.cmake)
