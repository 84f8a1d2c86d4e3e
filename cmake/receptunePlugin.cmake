# receptune_add_plugin(<name> SOURCES <file>... [LINK_LIBRARIES <lib>...])
#
# Builds lib<name>.so, a MODULE library (loaded with dlopen, never linked against) for
#     receptune --plugin path/to/lib<name>.so COMMAND ...
# It links receptune::framework (the registries live in libreceptune.so, so the plugin's
# registrations land in the same registry as the built-ins), compiles as C++17 like the
# framework, and links with --no-undefined so that a missing definition fails at build time
# instead of at dlopen.
function(receptune_add_plugin name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINK_LIBRARIES" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "receptune_add_plugin(${name}): no SOURCES given")
  endif()
  if(ARG_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "receptune_add_plugin(${name}): unknown arguments ${ARG_UNPARSED_ARGUMENTS}")
  endif()
  add_library(${name} MODULE ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE receptune::framework ${ARG_LINK_LIBRARIES})
  target_compile_features(${name} PRIVATE cxx_std_17)
  set_target_properties(${name} PROPERTIES CXX_EXTENSIONS OFF)
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    target_link_options(${name} PRIVATE "LINKER:--no-undefined")
  endif()
endfunction()
