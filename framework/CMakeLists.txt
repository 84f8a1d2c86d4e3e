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
if(TARGET tomlplusplus::tomlplusplus)
  target_link_libraries(framework PRIVATE tomlplusplus::tomlplusplus)
endif()
target_link_libraries(framework PRIVATE Boost::boost)
# Where the bundled problems (benchmarks/problems) are: installed, relative to the library
# (cmake/receptuneInstall.cmake puts them there), else in the source tree for a build-tree run.
include(GNUInstallDirs)
file(RELATIVE_PATH RECEPTUNE_LIB_TO_PROBLEMS ${CMAKE_INSTALL_FULL_LIBDIR} ${CMAKE_INSTALL_FULL_DATADIR}/receptune/problems)
target_compile_definitions(framework PRIVATE RECEPTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           RECEPTUNE_LIB_TO_PROBLEMS="${RECEPTUNE_LIB_TO_PROBLEMS}")
