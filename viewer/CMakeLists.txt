# The HTML replay (issue 5). viewer/build.mjs bundles src/ with three.js (npm, pinned by
# package-lock.json) into one page template with esbuild, and writes it as a C++ source that is
# compiled into caravan_io, so WriteReplay needs no file beside the binary, in the build tree or
# installed. Included from the root after the module libraries: add_subdirectory(viewer).
if(NOT TARGET caravan_io)
  message(FATAL_ERROR "viewer/: add_subdirectory(viewer) must come after the module libraries (caravan_io)")
endif()

find_program(CARAVAN_NODE NAMES node nodejs DOC "node, to bundle the replay viewer")
if(NOT CARAVAN_NODE)
  message(WARNING "viewer/: node not found, so replay.html will hold the run data without the 3D viewer; "
                  "run scripts/setup and configure again")
  return()
endif()

set(template_html ${CMAKE_CURRENT_BINARY_DIR}/replay_template.html)
set(template_cpp ${CMAKE_CURRENT_BINARY_DIR}/replay_template_data.cpp)
file(GLOB viewer_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.js ${CMAKE_CURRENT_SOURCE_DIR}/src/*.html)
add_custom_command(
  OUTPUT ${template_html} ${template_cpp}
  COMMAND ${CARAVAN_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs --out ${template_html} --cpp ${template_cpp}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${viewer_sources}
          ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "Bundling the replay viewer (three.js, esbuild)"
  VERBATIM)
add_custom_target(caravan_viewer DEPENDS ${template_html} ${template_cpp})

# The generated source is visible here and in the root directory (policy CMP0118).
target_sources(caravan_io PRIVATE ${template_cpp})
target_compile_definitions(caravan_io PRIVATE CARAVAN_REPLAY_TEMPLATE_EMBEDDED)
add_dependencies(caravan_io caravan_viewer)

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
