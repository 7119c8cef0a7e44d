# The libFuzzer target for the scenario loader (-DCARAVAN_FUZZ=ON, clang only); scripts/fuzz builds it
# in build-sanitize/ (shared with scripts/sanitize) with the whole tree instrumented. The regression inputs replay as a ctest.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "fuzz/: CARAVAN_FUZZ needs clang (got ${CMAKE_CXX_COMPILER_ID}); no fuzz target")
  return()
endif()
add_executable(scenario_fuzz scenario_fuzz.cpp)
target_compile_options(scenario_fuzz PRIVATE -fsanitize=fuzzer)
target_link_options(scenario_fuzz PRIVATE -fsanitize=fuzzer)
target_link_libraries(scenario_fuzz PRIVATE caravan_io caravan_warnings)
if(CARAVAN_BUILD_TESTS)
  # Every input in fuzz/regressions/ once, no fuzzing.
  add_test(NAME fuzz_scenario_regressions COMMAND scenario_fuzz -runs=0 ${PROJECT_SOURCE_DIR}/fuzz/regressions)
  set_tests_properties(fuzz_scenario_regressions PROPERTIES LABELS fuzz TIMEOUT 300)
endif()
