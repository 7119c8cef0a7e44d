# Every public header documents what it declares (issue 13, item 6): runs Doxygen with docs/Doxyfile
# (WARN_IF_UNDOCUMENTED, WARN_AS_ERROR = FAIL_ON_WARNINGS) over include/caravan and fails on any
# warning, listing them; then checks that the reference was written (the Mpc class's page), so that a
# Doxyfile reading no header cannot pass. Run by ctest:
#   cmake -DDOXYGEN=... -DSOURCE_DIR=... -DWORK=... -P doxygen_test.cmake
cmake_minimum_required(VERSION 3.25)
foreach(var DOXYGEN SOURCE_DIR WORK)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "doxygen_test.cmake: -D${var}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/build)  # Doxygen creates only the last level of OUTPUT_DIRECTORY
set(ENV{CARAVAN_SOURCE_DIR} "${SOURCE_DIR}/")
set(ENV{CARAVAN_DOXYGEN_OUT} "${WORK}/")
execute_process(COMMAND ${DOXYGEN} ${SOURCE_DIR}/docs/Doxyfile WORKING_DIRECTORY ${WORK}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT err STREQUAL "")
  string(REGEX MATCHALL "[^\n]*warning:[^\n]*" warnings "${err}")
  list(LENGTH warnings n)
  message(FATAL_ERROR "doxygen_test: Doxygen failed (exit ${rc}) with ${n} warnings on include/caravan; document each:\n${err}")
endif()
set(page ${WORK}/build/doxygen/html/classcaravan_1_1Mpc.html)
if(NOT EXISTS ${page})
  message(FATAL_ERROR "doxygen_test: Doxygen wrote no ${page}: docs/Doxyfile read no header?")
endif()
file(READ ${page} html)
if(NOT html MATCHES "Step")
  message(FATAL_ERROR "doxygen_test: ${page} does not document Mpc::Step")
endif()
message(STATUS "doxygen_test: include/caravan documented without a warning (${WORK}/build/doxygen/html/index.html)")
