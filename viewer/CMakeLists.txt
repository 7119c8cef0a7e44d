# The HTML replay (issue 5). viewer/build.mjs bundles src/ with three.js (npm, pinned by
# package-lock.json) into one page template with esbuild, and writes it as a C++ source that is
# compiled into caravan_io, so WriteReplay needs no file beside the binary, in the build tree or
# installed. The bundling needs node and (once) the network for npm ci, so it is not part of the
# build (issue 13, item 4): scripts/setup runs scripts/bundle_viewer, which writes the bundle into
# CARAVAN_VIEWER_BUNDLE_DIR with a stamp of its inputs; the build compiles it in and checks the stamp.
# -DCARAVAN_VIEWER=OFF builds everything else. Included from the root after the module libraries.
if(NOT TARGET caravan_io)
  message(FATAL_ERROR "viewer/: add_subdirectory(viewer) must come after the module libraries (caravan_io)")
endif()
if(NOT CARAVAN_VIEWER)
  message(STATUS "viewer/: CARAVAN_VIEWER=OFF: replay.html will hold the run data without the 3D viewer")
  return()
endif()

set(CARAVAN_VIEWER_BUNDLE_DIR ${PROJECT_BINARY_DIR}/viewer-bundle CACHE PATH
    "Where scripts/bundle_viewer wrote the replay viewer bundle (replay_template_data.cpp, inputs.sha256)")
set(template_cpp ${CARAVAN_VIEWER_BUNDLE_DIR}/replay_template_data.cpp)
set(stamp_script ${PROJECT_SOURCE_DIR}/cmake/viewer_bundle_stamp.cmake)
set(stamp_args -DVIEWER_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DBUNDLE_DIR=${CARAVAN_VIEWER_BUNDLE_DIR} -DMODE=check)
# Missing at configure time: say so now, with the command to run.
if(NOT EXISTS ${template_cpp} OR NOT EXISTS ${CARAVAN_VIEWER_BUNDLE_DIR}/inputs.sha256)
  message(FATAL_ERROR "viewer/: the replay viewer bundle is missing from ${CARAVAN_VIEWER_BUNDLE_DIR}. "
    "Run `scripts/bundle_viewer ${CARAVAN_VIEWER_BUNDLE_DIR}` (scripts/setup runs it for "
    "\${CARAVAN_BUILD_DIR:-build}/viewer-bundle; the first run needs the network for npm ci), or "
    "configure with -DCARAVAN_VIEWER=OFF to build without the 3D viewer.")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} ${stamp_args} -P ${stamp_script}
                RESULT_VARIABLE stamp_rc ERROR_VARIABLE stamp_error)
if(NOT stamp_rc EQUAL 0)
  # Stale: the build fails below unless the bundle is remade before it runs.
  message(WARNING "viewer/: ${stamp_error}")
endif()

# Stale at build time (viewer/ edited or updated since the bundle was made): the build fails, naming
# the command, rather than compiling an old viewer in.
file(GLOB_RECURSE viewer_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
set(checked ${CMAKE_CURRENT_BINARY_DIR}/viewer_bundle.checked)
add_custom_command(
  OUTPUT ${checked}
  COMMAND ${CMAKE_COMMAND} ${stamp_args} -DCHECKED=${checked} -P ${stamp_script}
  DEPENDS ${stamp_script} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${viewer_sources}
          ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
          ${CARAVAN_VIEWER_BUNDLE_DIR}/inputs.sha256 ${template_cpp}
  COMMENT "Checking the replay viewer bundle in ${CARAVAN_VIEWER_BUNDLE_DIR}"
  VERBATIM)
add_custom_target(caravan_viewer DEPENDS ${checked})

target_sources(caravan_io PRIVATE ${template_cpp})
target_compile_definitions(caravan_io PRIVATE CARAVAN_REPLAY_TEMPLATE_EMBEDDED)
add_dependencies(caravan_io caravan_viewer)

# The page's tests run in node (and headless Chromium): without node they are left out.
find_program(CARAVAN_NODE NAMES node nodejs DOC "node, to run the replay viewer's tests")
if(NOT CARAVAN_NODE)
  message(STATUS "viewer/: node not found: the viewer's tests are left out")
  return()
endif()

if(CARAVAN_BUILD_TESTS)
  enable_testing()
  # Writes replay.html for run folders (what `caravan replay` does), for the browser test.
  add_executable(viewer_write_replay test/write_replay_main.cpp)
  target_link_libraries(viewer_write_replay PRIVATE caravan_io caravan_warnings)

  # Kinematics and data lookups of the page, in node (no browser).
  add_test(NAME viewer_unit_test COMMAND ${CARAVAN_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/test/unit/)
  set_tests_properties(viewer_unit_test PROPERTIES LABELS "viewer" TIMEOUT 120)

  # The replay of a short push run (the real one when the caravan tool exists, else the synthetic
  # fixture) and of a 3-robot run in headless Chromium; the screenshot goes to the build tree.
  find_program(CARAVAN_CHROMIUM NAMES chromium chromium-browser DOC "headless browser for the replay test")
  add_test(NAME viewer_browser_test
    COMMAND ${CARAVAN_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/test/browser_test.mjs
            --write-replay $<TARGET_FILE:viewer_write_replay>
            --build-dir ${PROJECT_BINARY_DIR} --source-dir ${PROJECT_SOURCE_DIR}
            --work ${CMAKE_CURRENT_BINARY_DIR}/browser_test
            --chromium "${CARAVAN_CHROMIUM}"
            --screenshot ${CMAKE_CURRENT_BINARY_DIR}/browser_test/replay.png)
  set_tests_properties(viewer_browser_test PROPERTIES LABELS "viewer;browser" TIMEOUT 600)

  # `cmake --build BUILD --target viewer_screenshot` refreshes docs/replay.png for the README.
  add_custom_target(viewer_screenshot
    COMMAND ${CARAVAN_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/test/browser_test.mjs
            --write-replay $<TARGET_FILE:viewer_write_replay>
            --build-dir ${PROJECT_BINARY_DIR} --source-dir ${PROJECT_SOURCE_DIR}
            --work ${CMAKE_CURRENT_BINARY_DIR}/screenshot
            --chromium "${CARAVAN_CHROMIUM}"
            --screenshot ${PROJECT_SOURCE_DIR}/docs/replay.png --full-push
    DEPENDS viewer_write_replay
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "Screenshot of the push replay to docs/replay.png"
    VERBATIM)
endif()
