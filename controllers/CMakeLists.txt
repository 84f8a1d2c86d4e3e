# Each built-in controller structure is one .cpp that registers itself (RECEPTUNE_REGISTER_CONTROLLER).
file(GLOB RECEPTUNE_CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(builtin_controllers OBJECT ${RECEPTUNE_CONTROLLER_SOURCES})
target_link_libraries(builtin_controllers PUBLIC framework)
target_compile_options(builtin_controllers PRIVATE -Wall -Wextra)
# PIDF's pass over the search grid (output_transfer_on_axis) has an AVX2 clone
# (framework/src/simd_clones.hpp); without contraction both give output_transfer's bits.
target_include_directories(builtin_controllers PRIVATE ${PROJECT_SOURCE_DIR}/framework/src)
if(RECEPTUNE_HAVE_FP_CONTRACT_OFF)  # checked in framework/CMakeLists.txt
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/pidf.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
endif()
