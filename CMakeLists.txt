cmake_minimum_required(VERSION 3.25)
project(caravan VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Centralized MPC for collaborative loco-manipulation")
include(GNUInstallDirs)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CARAVAN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CARAVAN_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(CARAVAN_WERROR "Treat warnings as errors" OFF)
# Tuning for the build machine gives the benchmark numbers in the README. It is a build-tree setting:
# the exported targets never carry -march=native (see "Installing" in the README), but the installed
# libraries compiled with it need this CPU's instruction sets: switch it off for a package to ship.
option(CARAVAN_NATIVE "Compile the libraries, tests, benchmarks and tool with -march=native" ON)
# The 3D replay viewer is a bundle that scripts/setup makes (npm, network) and the build only compiles
# in; OFF builds everything else, and replay.html then holds the data without the 3D scene.
option(CARAVAN_VIEWER "Compile the replay viewer bundle (made by scripts/setup) into caravan_io" ON)
option(CARAVAN_FUZZ "Build the libFuzzer target fuzz/scenario_fuzz (clang only; see scripts/fuzz)" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# The full-body plant (issue 9): Debian's libmujoco-dev 2.2.2.
find_package(mujoco 2.2 REQUIRED)

add_library(caravan_warnings INTERFACE)
target_compile_options(caravan_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${CARAVAN_WERROR}>:-Werror>)
# GCC 12 reports false "may be used uninitialized" inside its own AVX-512 intrinsics when Eigen
# is inlined with -march=native (GCC bug 105593); the warning stays on everywhere else.
if(CARAVAN_NATIVE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(caravan_warnings INTERFACE -Wno-maybe-uninitialized)
endif()

# -march=native for everything built in this tree (libraries, tests, benchmarks, tool), linked as a
# $<BUILD_INTERFACE:...> so that it never reaches the exported targets. A consumer of an installed
# native build compiles Eigen for another instruction set than the library did, so the package pins
# Eigen's alignment to the library's (EIGEN_MAX_ALIGN_BYTES): fixed-size members such as a
# Quaterniond then have the same layout on both sides of the API.
add_library(caravan_native INTERFACE)
set(CARAVAN_EIGEN_ALIGN_BYTES "")
if(CARAVAN_NATIVE)
  target_compile_options(caravan_native INTERFACE -march=native)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -march=native -dM -E -x c++ /dev/null
                  OUTPUT_VARIABLE native_macros RESULT_VARIABLE native_rc ERROR_QUIET)
  # Eigen's own choice (Eigen/src/Core/util/ConfigureVectorization.h): 64 with AVX-512, 32 with AVX.
  if(NOT native_rc EQUAL 0)
    message(FATAL_ERROR "CARAVAN_NATIVE: ${CMAKE_CXX_COMPILER} -march=native failed; configure with -DCARAVAN_NATIVE=OFF")
  elseif(native_macros MATCHES "#define __AVX512F__ ")
    set(CARAVAN_EIGEN_ALIGN_BYTES 64)
  elseif(native_macros MATCHES "#define __AVX__ ")
    set(CARAVAN_EIGEN_ALIGN_BYTES 32)
  endif()
endif()

# One static library per concept (src/<module>/*.cpp), so that each module builds and tests on its
# own; `caravan::caravan` links them all.
set(CARAVAN_MODULES model terrain gait qp ocp sqp mpc sim io)
set(caravan_model_DEPS)
set(caravan_terrain_DEPS caravan_model)
set(caravan_gait_DEPS)
set(caravan_qp_DEPS)
set(caravan_ocp_DEPS caravan_model caravan_terrain caravan_gait caravan_qp)
set(caravan_sqp_DEPS caravan_ocp caravan_qp)
set(caravan_mpc_DEPS caravan_sqp)
set(caravan_sim_DEPS caravan_mpc)
set(caravan_io_DEPS caravan_sim)
foreach(module ${CARAVAN_MODULES})
  set(target caravan_${module})
  file(GLOB_RECURSE ${target}_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${module}/*.cpp)
  if(NOT ${target}_SOURCES)
    add_library(${target} INTERFACE)
    target_link_libraries(${target} INTERFACE ${${target}_DEPS} Eigen3::Eigen)
    target_include_directories(${target} INTERFACE
      $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
    continue()
  endif()
  add_library(${target} STATIC ${${target}_SOURCES})
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${module})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
  target_link_libraries(${target} PUBLIC ${${target}_DEPS} Eigen3::Eigen $<BUILD_INTERFACE:caravan_native>
                        PRIVATE yaml-cpp tinyxml2::tinyxml2 nlohmann_json::nlohmann_json
                                $<BUILD_INTERFACE:caravan_warnings>)
  if(CARAVAN_EIGEN_ALIGN_BYTES)
    target_compile_definitions(${target} INTERFACE
      $<INSTALL_INTERFACE:EIGEN_MAX_ALIGN_BYTES=${CARAVAN_EIGEN_ALIGN_BYTES}>
      $<INSTALL_INTERFACE:EIGEN_MAX_STATIC_ALIGN_BYTES=${CARAVAN_EIGEN_ALIGN_BYTES}>)
  endif()
endforeach()
# Where DataDirectory() looks for data/ (src/model/data_directory.cpp) after $CARAVAN_DATA_DIR and
# PREFIX/share/caravan relative to the program or shared library that holds the code: the source
# tree's data/ for the programs of this build tree, else the configured prefix. A moved or copied
# install needs neither.
target_compile_definitions(caravan_model PRIVATE CARAVAN_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                           CARAVAN_BINARY_DIR="${PROJECT_BINARY_DIR}"
                           CARAVAN_INSTALL_DATADIR="${CMAKE_INSTALL_DATADIR}/caravan"
                           CARAVAN_INSTALL_PREFIX_DATADIR="${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/caravan")
target_link_libraries(caravan_model PRIVATE ${CMAKE_DL_LIBS})
target_link_libraries(caravan_sim PUBLIC mujoco::mujoco)
# The stage workers of OcpSettings::threads.
find_package(Threads REQUIRED)
target_link_libraries(caravan_ocp PUBLIC Threads::Threads)
add_library(caravan INTERFACE)
add_library(caravan::caravan ALIAS caravan)
foreach(module ${CARAVAN_MODULES})
  target_link_libraries(caravan INTERFACE caravan_${module})
endforeach()

# The HTML replay: compiles the page that scripts/setup bundled (three.js) into caravan_io.
add_subdirectory(viewer)

if(EXISTS ${PROJECT_SOURCE_DIR}/apps/CMakeLists.txt)
  add_subdirectory(apps)
endif()

if(CARAVAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CARAVAN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(CARAVAN_FUZZ)
  add_subdirectory(fuzz)
endif()
# The Python bindings (option CARAVAN_PYTHON; skipped with a message without pybind11 and numpy).
add_subdirectory(python)

include(CMakePackageConfigHelpers)
set(CARAVAN_ALL_TARGETS caravan)
foreach(module ${CARAVAN_MODULES})
  list(APPEND CARAVAN_ALL_TARGETS caravan_${module})
endforeach()
install(TARGETS ${CARAVAN_ALL_TARGETS} caravan_warnings EXPORT caravanTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/caravan DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY data/robots data/presets DESTINATION ${CMAKE_INSTALL_DATADIR}/caravan)
install(EXPORT caravanTargets NAMESPACE caravan:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/caravan)
configure_package_config_file(cmake/caravanConfig.cmake.in
  ${PROJECT_BINARY_DIR}/caravanConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/caravan)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/caravanConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/caravanConfig.cmake ${PROJECT_BINARY_DIR}/caravanConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/caravan)
