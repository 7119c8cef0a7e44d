# The command-line tool: `caravan run [SCENARIO] [--out DIR]`, `caravan replay RUN_DIR`. The target
# is caravan_cli (the name `caravan` is the interface library); the program is apps/caravan.
find_package(CLI11 REQUIRED)

add_executable(caravan_cli caravan.cpp)
set_target_properties(caravan_cli PROPERTIES OUTPUT_NAME caravan)
target_link_libraries(caravan_cli PRIVATE caravan::caravan CLI11::CLI11 caravan_warnings)
install(TARGETS caravan_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/caravan/scenarios
        FILES_MATCHING PATTERN "*.yaml")

# The CLI tests (tests/io/cli_test.cpp) run this binary: build it with them. The test target is
# defined later (tests/ is added after apps/), hence the deferred call.
function(caravan_cli_test_depends)
  foreach(test io_cli_test io_sweep_cli_test)
    if(TARGET ${test})
      add_dependencies(${test} caravan_cli)
    endif()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL caravan_cli_test_depends)
