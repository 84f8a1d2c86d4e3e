find_package(GTest REQUIRED)
include(GoogleTest)
# One test executable per test_*.cpp; every executable links the built-in plugins.
file(GLOB RECEPTUNE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${RECEPTUNE_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE framework receptune_bench builtin_controllers builtin_optimizers
                        nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    RECEPTUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    RECEPTUNE_BINARY="$<TARGET_FILE:receptune>")
  add_dependencies(${name} receptune)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endforeach()
# The Ipopt/pagmo classes themselves (not through the registry, which opens them as a module).
target_link_libraries(test_optimizers_gradient PRIVATE module_optimizer_objects)
# The index kernel's own test reads its internal header.
target_include_directories(test_simulation_kernel PRIVATE ${PROJECT_SOURCE_DIR}/framework/src)
# The worker threads' test reads their internal header.
target_include_directories(test_batch_pool PRIVATE ${PROJECT_SOURCE_DIR}/framework/src)

# Hostile inputs against the tool (tests/hostile/*.sh, one ctest test per category so that they
# run in parallel): one-line errors, no signal, no hang, the right verdicts on numeric abuse.
foreach(category problems cli suites plugins numeric)
  add_test(NAME hostile_${category}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/hostile/run_hostile.sh $<TARGET_FILE:receptune> ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/plugins ${category})
  set_tests_properties(hostile_${category} PROPERTIES TIMEOUT 300)
endforeach()

# Plugins built in the tree for the tests: the examples of plugins/examples (so that the
# registry-driven conformance suite covers them) and a hostile optimizer (test_hostile_optimizer).
include(${PROJECT_SOURCE_DIR}/cmake/receptunePlugin.cmake)
set(RECEPTUNE_TEST_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/plugins)
foreach(plugin one_plus_one_es pidf)
  receptune_add_plugin(example_${plugin} SOURCES ${PROJECT_SOURCE_DIR}/plugins/examples/${plugin}.cpp)
  set_target_properties(example_${plugin} PROPERTIES OUTPUT_NAME ${plugin}
                        LIBRARY_OUTPUT_DIRECTORY ${RECEPTUNE_TEST_PLUGIN_DIR}/examples)
endforeach()
receptune_add_plugin(plugin_hostile_optimizer SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/plugins/hostile_optimizer.cpp)
set_target_properties(plugin_hostile_optimizer PROPERTIES OUTPUT_NAME hostile_optimizer
                      LIBRARY_OUTPUT_DIRECTORY ${RECEPTUNE_TEST_PLUGIN_DIR})
# A controller that breaks its contract (tests/plugins/hostile_controller.cpp) and five copies
# whose registration misbehaves (HOSTILE_REGISTRATION 1..5), for tests/hostile/plugins.sh.
receptune_add_plugin(plugin_hostile_controller SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/plugins/hostile_controller.cpp)
set_target_properties(plugin_hostile_controller PROPERTIES OUTPUT_NAME hostile_controller
                      LIBRARY_OUTPUT_DIRECTORY ${RECEPTUNE_TEST_PLUGIN_DIR})
foreach(variant 1 2 3 4 5)
  receptune_add_plugin(plugin_hostile_registration_${variant}
                       SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/plugins/hostile_controller.cpp)
  target_compile_definitions(plugin_hostile_registration_${variant} PRIVATE HOSTILE_REGISTRATION=${variant})
  set_target_properties(plugin_hostile_registration_${variant} PROPERTIES OUTPUT_NAME hostile_registration_${variant}
                        LIBRARY_OUTPUT_DIRECTORY ${RECEPTUNE_TEST_PLUGIN_DIR})
endforeach()
foreach(src ${RECEPTUNE_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_dependencies(${name} example_one_plus_one_es example_pidf plugin_hostile_optimizer)
  target_compile_definitions(${name} PRIVATE RECEPTUNE_EXAMPLE_PLUGIN_DIR="${RECEPTUNE_TEST_PLUGIN_DIR}/examples"
                             RECEPTUNE_TEST_PLUGIN_DIR="${RECEPTUNE_TEST_PLUGIN_DIR}")
endforeach()
