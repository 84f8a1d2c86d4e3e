# Each built-in controller structure is one .cpp that registers itself (RECEPTUNE_REGISTER_CONTROLLER).
file(GLOB RECEPTUNE_CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(builtin_controllers OBJECT ${RECEPTUNE_CONTROLLER_SOURCES})
target_link_libraries(builtin_controllers PUBLIC framework)
target_compile_options(builtin_controllers PRIVATE -Wall -Wextra)
