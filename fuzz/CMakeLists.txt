# libFuzzer targets (RECEPTUNE_FUZZ=ON, clang): each links the framework, built with
# -fsanitize=fuzzer-no-link,address,undefined by the top-level option, plus the fuzzer driver.
foreach(target fuzz_problem fuzz_frf_csv)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE framework builtin_controllers)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
