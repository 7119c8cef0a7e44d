# Python bindings (issue 13): the package `caravan` (python/caravan/__init__.py and the extension module
# caravan._caravan from python/src/bindings.cpp) is assembled in ${PROJECT_BINARY_DIR}/python/caravan;
# `import caravan` works with PYTHONPATH=<build>/python (README, "Python"). Nothing is installed.
# Needs Debian's pybind11-dev, python3-dev and python3-numpy (scripts/setup); skipped with a message
# when one is missing. The tests also need python3-pytest, the example python3-matplotlib.
option(CARAVAN_PYTHON "Build the Python bindings (pybind11, numpy)" ON)
if(NOT CARAVAN_PYTHON)
  return()
endif()

# Debian's interpreter, which has numpy, when nothing else was asked for (a pyenv shim first on PATH
# may have no numpy).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 3.9 COMPONENTS Interpreter Development.Module)
set(caravan_python_missing)
if(NOT Python3_Interpreter_FOUND OR NOT Python3_Development.Module_FOUND)
  list(APPEND caravan_python_missing "python3-dev")
else()
  find_package(pybind11 2.6 CONFIG QUIET)
  if(NOT pybind11_FOUND)
    list(APPEND caravan_python_missing "pybind11-dev")
  endif()
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE caravan_numpy_rc
                  OUTPUT_QUIET ERROR_QUIET)
  if(NOT caravan_numpy_rc EQUAL 0)
    list(APPEND caravan_python_missing "python3-numpy")
  endif()
endif()
if(caravan_python_missing)
  string(REPLACE ";" " " caravan_python_missing "${caravan_python_missing}")
  message(STATUS "CARAVAN_PYTHON: the Python bindings are skipped: missing ${caravan_python_missing} "
                 "for ${Python3_EXECUTABLE} (scripts/setup installs them; -DCARAVAN_PYTHON=OFF silences this)")
  return()
endif()
message(STATUS "CARAVAN_PYTHON: bindings for ${Python3_EXECUTABLE} (${Python3_VERSION}) in ${PROJECT_BINARY_DIR}/python")

set(caravan_python_dir ${PROJECT_BINARY_DIR}/python/caravan)
# NO_EXTRAS: no link-time optimization (a long link on two cores for no measured gain).
pybind11_add_module(caravan_python MODULE NO_EXTRAS src/bindings.cpp)
target_link_libraries(caravan_python PRIVATE caravan caravan_warnings)
set_target_properties(caravan_python PROPERTIES OUTPUT_NAME _caravan LIBRARY_OUTPUT_DIRECTORY ${caravan_python_dir})
# The pure-Python half of the package, copied next to the module at build time.
add_custom_command(OUTPUT ${caravan_python_dir}/__init__.py
                   COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/caravan/__init__.py
                           ${caravan_python_dir}/__init__.py
                   DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/caravan/__init__.py)
add_custom_target(caravan_python_package ALL DEPENDS ${caravan_python_dir}/__init__.py)
add_dependencies(caravan_python caravan_python_package)

if(NOT CARAVAN_BUILD_TESTS)
  return()
endif()
# The C++ reference the plan test compares the bindings' plan with.
add_executable(caravan_plan_reference plan_reference.cpp)
target_link_libraries(caravan_plan_reference PRIVATE caravan nlohmann_json::nlohmann_json caravan_warnings)

execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest" RESULT_VARIABLE caravan_pytest_rc
                OUTPUT_QUIET ERROR_QUIET)
if(NOT caravan_pytest_rc EQUAL 0)
  message(STATUS "CARAVAN_PYTHON: the Python tests are skipped: ${Python3_EXECUTABLE} has no pytest (python3-pytest)")
else()
  set(caravan_python_test_env "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
      "CARAVAN_SOURCE_DIR=${PROJECT_SOURCE_DIR}" "CARAVAN_PLAN_REFERENCE=$<TARGET_FILE:caravan_plan_reference>")
  if(TARGET caravan_cli)
    list(APPEND caravan_python_test_env "CARAVAN_CLI=$<TARGET_FILE:caravan_cli>")
  endif()
  add_test(NAME python_bindings
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_bindings PROPERTIES LABELS python ENVIRONMENT "${caravan_python_test_env}")
endif()

execute_process(COMMAND ${Python3_EXECUTABLE} -c "import matplotlib" RESULT_VARIABLE caravan_mpl_rc
                OUTPUT_QUIET ERROR_QUIET)
if(NOT caravan_mpl_rc EQUAL 0)
  message(STATUS "CARAVAN_PYTHON: examples/python/push.py is not tested: no matplotlib (python3-matplotlib)")
else()
  add_test(NAME python_example_push
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/python/push.py
                   --out ${CMAKE_CURRENT_BINARY_DIR}/push_example --png ${CMAKE_CURRENT_BINARY_DIR}/push_example/fig5.png)
  set_tests_properties(python_example_push PROPERTIES LABELS python ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;MPLBACKEND=Agg")
endif()

# The Python quick start of docs/api.md (no matplotlib): exits 1 unless the plan and the run are right.
add_test(NAME python_example_quickstart
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/python/quickstart.py
                 ${CMAKE_CURRENT_BINARY_DIR}/quickstart_example)
set_tests_properties(python_example_quickstart PROPERTIES LABELS python ENVIRONMENT
  "PYTHONPATH=${PROJECT_BINARY_DIR}/python")
