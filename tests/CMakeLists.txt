find_package(GTest REQUIRED)
include(GoogleTest)

# Header-only helpers (tests/testing/*.hpp): finite differences, counting allocator, fixtures.
add_library(caravan_testing_base INTERFACE)
target_include_directories(caravan_testing_base INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(caravan_testing_base INTERFACE GTest::gtest Eigen3::Eigen)
target_compile_definitions(caravan_testing_base INTERFACE
  CARAVAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CARAVAN_BINARY_DIR="${PROJECT_BINARY_DIR}")

# One executable per test file, named after its folder and file: tests/model/dynamics_test.cpp
# becomes model_dynamics_test.
set(CARAVAN_SCENARIO_SUITES "*Experiments.*")
file(GLOB_RECURSE CARAVAN_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${CARAVAN_TEST_SOURCES})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${src})
  string(REGEX REPLACE "\\.cpp$" "" name ${rel})
  string(REPLACE "/" "_" name ${name})
  # A test links only its own module (and what that module needs), so modules build independently.
  string(REGEX MATCH "^[^/]+" module ${rel})
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE caravan_testing_base caravan_${module} GTest::gtest_main
                                        caravan_warnings)
  # The label `scenario` instead of `unit` on the scenario outcome tests (whole closed-loop runs of the
  # shipped experiments, suites named *Experiments), which scripts/sanitize leaves out. One label each:
  # gtest_discover_tests passes PROPERTIES on as a flat list, so a list of labels would not survive.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${CARAVAN_SCENARIO_SUITES}"
                       PROPERTIES LABELS unit)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${CARAVAN_SCENARIO_SUITES}"
                       PROPERTIES LABELS scenario)
endforeach()

# The installed package (issue 13, items 2 and 3): install, move the prefix, build examples/cpp
# against it and run it from there (tests/package/relocated_install_test.cmake).
add_test(NAME package_relocated_install_test
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package_test -DGENERATOR=${CMAKE_GENERATOR}
          -DCXX=${CMAKE_CXX_COMPILER} -P ${CMAKE_CURRENT_SOURCE_DIR}/package/relocated_install_test.cmake)
set_tests_properties(package_relocated_install_test PROPERTIES LABELS "package" TIMEOUT 900)

# The reference documentation (issue 13, item 6). docs/api.md shows the two quick starts that ctest runs
# (examples/cpp/quickstart.cpp in package_relocated_install_test, examples/python/quickstart.py in
# python_example_quickstart): docs_snippets checks that its blocks equal the files.
add_test(NAME docs_snippets
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DDOC=docs/api.md
          -DFILES=examples/cpp/quickstart.cpp,examples/python/quickstart.py
          -P ${CMAKE_CURRENT_SOURCE_DIR}/docs/snippets_test.cmake)
set_tests_properties(docs_snippets PROPERTIES LABELS "docs")
# docs_doxygen: Doxygen (Debian's doxygen, scripts/setup) over include/caravan with every warning an
# error, an undocumented public symbol included (docs/Doxyfile); the HTML lands in the test's folder.
find_program(CARAVAN_DOXYGEN doxygen)
if(CARAVAN_DOXYGEN)
  add_test(NAME docs_doxygen
    COMMAND ${CMAKE_COMMAND} -DDOXYGEN=${CARAVAN_DOXYGEN} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
            -DWORK=${CMAKE_CURRENT_BINARY_DIR}/docs_doxygen -P ${CMAKE_CURRENT_SOURCE_DIR}/docs/doxygen_test.cmake)
  set_tests_properties(docs_doxygen PROPERTIES LABELS "docs")
else()
  message(STATUS "docs_doxygen is not run: no doxygen (Debian's doxygen; scripts/setup installs it)")
endif()
