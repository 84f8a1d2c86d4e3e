# Each built-in optimizer is one header/source pair that registers itself (RECEPTUNE_REGISTER_OPTIMIZER),
# except those that link heavy libraries (Ipopt, pagmo): their code is the shared module
# receptune_optimizer_module, opened on first use (lazy_optimizers.cpp registers them), so that
# start-up does not pay for those libraries.
set(RECEPTUNE_MODULE_OPTIMIZER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/ipopt_optimizer.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/pagmo_optimizer.cpp ${CMAKE_CURRENT_SOURCE_DIR}/optimizer_module.cpp)
file(GLOB RECEPTUNE_OPTIMIZER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM RECEPTUNE_OPTIMIZER_SOURCES ${RECEPTUNE_MODULE_OPTIMIZER_SOURCES})
find_package(Pagmo QUIET)

# The module's code, also linked directly by tests that use the classes themselves.
add_library(module_optimizer_objects OBJECT ${RECEPTUNE_MODULE_OPTIMIZER_SOURCES})
target_include_directories(module_optimizer_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(module_optimizer_objects PUBLIC framework PkgConfig::IPOPT Threads::Threads)
if(Pagmo_FOUND)
  target_link_libraries(module_optimizer_objects PUBLIC Pagmo::pagmo)
  target_compile_definitions(module_optimizer_objects PUBLIC RECEPTUNE_HAVE_PAGMO=1)
endif()
target_compile_options(module_optimizer_objects PRIVATE -Wall -Wextra)
# Beside libreceptune.so, in the build tree and installed (builtin_module_symbol finds it there).
add_library(receptune_optimizer_module MODULE)
target_link_libraries(receptune_optimizer_module PRIVATE module_optimizer_objects)
set_target_properties(receptune_optimizer_module PROPERTIES
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/framework INSTALL_RPATH "$ORIGIN")

add_library(builtin_optimizers OBJECT ${RECEPTUNE_OPTIMIZER_SOURCES})
target_include_directories(builtin_optimizers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(builtin_optimizers PUBLIC framework NLopt::nlopt Threads::Threads)
target_compile_definitions(builtin_optimizers PRIVATE
  RECEPTUNE_OPTIMIZER_MODULE="$<TARGET_FILE_NAME:receptune_optimizer_module>")
if(Pagmo_FOUND)
  target_compile_definitions(builtin_optimizers PUBLIC RECEPTUNE_HAVE_PAGMO=1)
endif()
# Whatever links the built-ins needs the module at run time.
add_dependencies(builtin_optimizers receptune_optimizer_module)
target_compile_options(builtin_optimizers PRIVATE -Wall -Wextra)
