# Out-of-tree receptune plugins, built against an installed receptune (docs/plugins.md):
#     cmake -S plugins/examples -B build-examples -DCMAKE_PREFIX_PATH=/where/receptune/is/installed
#     cmake --build build-examples
#     receptune --plugin build-examples/libpidf.so --plugin build-examples/libone_plus_one_es.so plugins
cmake_minimum_required(VERSION 3.20)
project(receptune_plugin_examples LANGUAGES CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(receptune 0.1 REQUIRED)

receptune_add_plugin(pidf SOURCES pidf.cpp)                        # controller structure "PIDF_example"
receptune_add_plugin(one_plus_one_es SOURCES one_plus_one_es.cpp)  # optimizer "one_plus_one_es"
