file(GLOB RECEPTUNE_FRAMEWORK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(framework SHARED ${RECEPTUNE_FRAMEWORK_SOURCES})
add_library(receptune::framework ALIAS framework)
set_target_properties(framework PROPERTIES OUTPUT_NAME receptune VERSION ${PROJECT_VERSION})
target_include_directories(framework PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(framework PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json Threads::Threads ${CMAKE_DL_LIBS})
target_compile_definitions(framework PUBLIC RECEPTUNE_VERSION_STRING="${PROJECT_VERSION}")
target_compile_options(framework PRIVATE -Wall -Wextra)
receptune_direct_calls(framework)  # CMakeLists.txt
if(TARGET tomlplusplus::tomlplusplus)
  target_link_libraries(framework PRIVATE tomlplusplus::tomlplusplus)
endif()
target_link_libraries(framework PRIVATE Boost::boost)
# LAPACK (dstemr, the modes of tridiagonal plants; top CMakeLists.txt): from the PIC archives,
# their symbols hidden (nothing outside libreceptune sees or interposes them, and the shared LAPACK
# another library of the process may load is not touched), or the shared LAPACK.
if(RECEPTUNE_LAPACK_PIC AND RECEPTUNE_BLAS_STATIC)
  target_link_libraries(framework PRIVATE ${RECEPTUNE_LAPACK_PIC} ${RECEPTUNE_BLAS_STATIC} m)
  target_link_options(framework PRIVATE "LINKER:--exclude-libs,liblapack_pic.a:libblas.a")
  target_compile_definitions(framework PRIVATE RECEPTUNE_LAPACK_STATIC=1)
else()
  target_link_libraries(framework PRIVATE LAPACK::LAPACK)
endif()
# Where the bundled problems (benchmarks/problems) are: installed, relative to the library
# (cmake/receptuneInstall.cmake puts them there), else in the source tree for a build-tree run.
include(GNUInstallDirs)
file(RELATIVE_PATH RECEPTUNE_LIB_TO_PROBLEMS ${CMAKE_INSTALL_FULL_LIBDIR} ${CMAKE_INSTALL_FULL_DATADIR}/receptune/problems)
target_compile_definitions(framework PRIVATE RECEPTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           RECEPTUNE_LIB_TO_PROBLEMS="${RECEPTUNE_LIB_TO_PROBLEMS}")
# The assessment kernel (loop_grid.cpp) vectorises its reductions (min, counts) with
# `#pragma omp simd` (-fopenmp-simd: the pragmas only, no OpenMP runtime); -fno-trapping-math lets
# it compute the crossing division on every lane, -ffp-contract=off keeps its AVX2 and baseline
# versions bit-identical (loop_grid.cpp). Without the flags the loops stay correct, only scalar.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-fopenmp-simd RECEPTUNE_HAVE_OPENMP_SIMD)
if(RECEPTUNE_HAVE_OPENMP_SIMD)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/loop_grid.cpp PROPERTIES COMPILE_OPTIONS "-fopenmp-simd;-fno-trapping-math;-ffp-contract=off")
  # The index kernel's per-step terms (index_kernel.cpp): lane-wise, no reduction, no contraction,
  # so its AVX2 and baseline versions give the same bits.
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/index_kernel.cpp PROPERTIES COMPILE_OPTIONS "-fopenmp-simd;-fno-trapping-math;-ffp-contract=off")
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/modal_form.cpp PROPERTIES COMPILE_OPTIONS "-fopenmp-simd")
  # The modal simulation's step kernel (modal_simulation.cpp): no contraction, so its AVX-512,
  # AVX2 and baseline versions give the same bits.
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/modal_simulation.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
endif()
# The small plants' LU (small_solve.cpp) performs Eigen's PartialPivLU operations to the bit: no
# contraction into fused multiply-adds, whatever flags the build adds (-march=native).
check_cxx_compiler_flag(-ffp-contract=off RECEPTUNE_HAVE_FP_CONTRACT_OFF)
if(RECEPTUNE_HAVE_FP_CONTRACT_OFF)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/small_solve.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
endif()
