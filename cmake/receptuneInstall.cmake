# Install rules and the CMake package (issue 6):
#     cmake --install BUILD --prefix P
# puts libreceptune.so into P/lib, the public headers into P/include/receptune, the `receptune`
# tool into P/bin and the package (receptuneConfig.cmake, version file, exported targets,
# receptunePlugin.cmake) into P/lib/cmake/receptune, so that an outside project does
#     find_package(receptune REQUIRED)
#     receptune_add_plugin(myplugin SOURCES myplugin.cpp)   # or link receptune::framework itself
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(RECEPTUNE_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/receptune)

# The plugin ABI number, from the one place it is defined, for the package's users.
file(STRINGS ${PROJECT_SOURCE_DIR}/framework/include/receptune/plugin_loader.hpp _abi_line
     REGEX "constexpr int kPluginAbiVersion = [0-9]+;")
string(REGEX MATCH "= ([0-9]+)" _abi_match "${_abi_line}")
set(RECEPTUNE_PLUGIN_ABI_VERSION "${CMAKE_MATCH_1}")
if(NOT RECEPTUNE_PLUGIN_ABI_VERSION)
  message(FATAL_ERROR "cannot read kPluginAbiVersion from framework/include/receptune/plugin_loader.hpp")
endif()

# The framework target's INSTALL_INTERFACE include directory is "include" (framework/CMakeLists.txt).
install(TARGETS framework EXPORT receptuneTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/framework/include/receptune DESTINATION include
        FILES_MATCHING PATTERN "*.hpp")

# The bench library the tool links (not part of the exported package: its interface uses
# nlohmann_json, which the package does not require).
install(TARGETS receptune_bench LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
# The built-in optimizers that link Ipopt and pagmo, opened on first use from beside libreceptune.so.
install(TARGETS receptune_optimizer_module LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
# The bench's MPI calls, opened from beside libreceptune.so by a bench started by an MPI launcher.
if(TARGET receptune_bench_mpi)
  install(TARGETS receptune_bench_mpi LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()

# The command-line tool, finding libreceptune.so next to it after installation.
install(TARGETS receptune RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
file(RELATIVE_PATH _bin_to_lib ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR} ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR})
set_property(TARGET receptune PROPERTY INSTALL_RPATH "$ORIGIN/${_bin_to_lib}")

# The bundled problems and suites, so that `receptune analyze mass_spring_1dof ...` and
# `receptune bench share/receptune/suites/quick.toml` work without the source tree (the library
# finds share/receptune/problems relative to itself: framework/CMakeLists.txt).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/benchmarks/problems/ DESTINATION ${CMAKE_INSTALL_DATADIR}/receptune/problems
        FILES_MATCHING PATTERN "*.toml" PATTERN "*.csv")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/benchmarks/suites/ DESTINATION ${CMAKE_INSTALL_DATADIR}/receptune/suites
        FILES_MATCHING PATTERN "*.toml")

install(EXPORT receptuneTargets NAMESPACE receptune:: FILE receptuneTargets.cmake
        DESTINATION ${RECEPTUNE_CMAKE_INSTALL_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/receptuneConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/receptuneConfig.cmake
                              INSTALL_DESTINATION ${RECEPTUNE_CMAKE_INSTALL_DIR})
# 0.x: a new minor version may change the C++ interfaces (the plugin loader enforces the same rule).
write_basic_package_version_file(${PROJECT_BINARY_DIR}/receptuneConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/receptuneConfig.cmake
              ${PROJECT_BINARY_DIR}/receptuneConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/receptunePlugin.cmake
        DESTINATION ${RECEPTUNE_CMAKE_INSTALL_DIR})
