# The installed package works wherever its prefix ends up (issue 13, items 2 and 3): installs this
# build tree into a temporary prefix, moves the prefix, builds examples/cpp against the moved prefix
# with find_package(caravan), installs the example there and runs it and the caravan tool from there,
# with no CARAVAN_DATA_DIR: both must find the data in the moved prefix. Also checks that the exported
# targets carry no -march=native. Run by ctest (tests/CMakeLists.txt):
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK=... -DGENERATOR=... -DCXX=... -P relocated_install_test.cmake
foreach(var BUILD_DIR SOURCE_DIR WORK GENERATOR CXX)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "relocated_install_test.cmake: -D${var}=... is required")
  endif()
endforeach()

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err WORKING_DIRECTORY ${WORK})
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${ARGN}\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
# Nothing may find the data by the environment, and the moved prefix's only copy of data/ is its own.
unset(ENV{CARAVAN_DATA_DIR})
unset(ENV{CARAVAN_REPLAY_TEMPLATE})

set(first ${WORK}/first-prefix)
set(moved ${WORK}/elsewhere/moved-prefix)
run("installing the build tree" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${first})

file(GLOB exported ${first}/lib*/cmake/caravan/*.cmake ${first}/lib/*/cmake/caravan/*.cmake)
if(NOT exported)
  message(FATAL_ERROR "no CMake package files under ${first}/lib*/cmake/caravan")
endif()
foreach(f ${exported})
  file(READ ${f} text)
  if(text MATCHES "march=native")
    message(FATAL_ERROR "${f} exports -march=native to every consumer")
  endif()
endforeach()

file(MAKE_DIRECTORY ${WORK}/elsewhere)
file(RENAME ${first} ${moved})
if(EXISTS ${first})
  message(FATAL_ERROR "${first} still exists after the move")
endif()

set(example_build ${WORK}/example-build)
run("configuring examples/cpp against the moved prefix"
    ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/cpp -B ${example_build} -G ${GENERATOR}
    -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${moved}
    -DCMAKE_INSTALL_PREFIX=${moved} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
file(STRINGS ${example_build}/CMakeCache.txt caravan_dir REGEX "^caravan_DIR:")
if(NOT caravan_dir MATCHES "^caravan_DIR:PATH=${moved}/")
  message(FATAL_ERROR "examples/cpp found another caravan package: ${caravan_dir}")
endif()
run("building examples/cpp" ${CMAKE_COMMAND} --build ${example_build})
run("installing examples/cpp into the moved prefix" ${CMAKE_COMMAND} --install ${example_build})

run("running the example from the moved prefix" ${moved}/bin/step_push)
message(STATUS "step_push:\n${run_output}")
if(NOT run_output MATCHES "data: ${moved}/share/caravan\n")
  message(FATAL_ERROR "step_push did not take its data from the moved prefix ${moved}/share/caravan")
endif()
string(REGEX MATCHALL "t = [0-9.]+ s: " steps "${run_output}")
list(LENGTH steps num_steps)
if(NOT num_steps EQUAL 5)
  message(FATAL_ERROR "step_push printed ${num_steps} control steps, not 5")
endif()

# The quick start of docs/api.md, against the installed package: it exits 1 unless every plan succeeded
# and the payload went where the command sent it.
run("running the C++ quick start from the moved prefix" ${moved}/bin/quickstart)
message(STATUS "quickstart:\n${run_output}")
if(NOT run_output MATCHES "every plan succeeded")
  message(FATAL_ERROR "quickstart did not report its plans")
endif()

# From its own build tree, outside the prefix, the example is pointed at the data by the environment.
set(ENV{CARAVAN_DATA_DIR} ${moved}/share/caravan)
run("running the example from its build tree with CARAVAN_DATA_DIR" ${example_build}/step_push)
if(NOT run_output MATCHES "data: ${moved}/share/caravan\n")
  message(FATAL_ERROR "step_push did not follow CARAVAN_DATA_DIR=${moved}/share/caravan")
endif()
unset(ENV{CARAVAN_DATA_DIR})

# The installed tool reads the robot URDFs through the presets: the MuJoCo model of the push team.
run("caravan model from the moved prefix" ${moved}/bin/caravan model ${moved}/share/caravan/scenarios/push.yaml
    --out ${WORK}/team.xml)
if(NOT EXISTS ${WORK}/team.xml)
  message(FATAL_ERROR "caravan model wrote no ${WORK}/team.xml")
endif()
