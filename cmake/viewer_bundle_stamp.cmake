# The stamp of the replay viewer bundle (issue 13, item 4): one SHA-256 over the files the bundle is
# made from, so that the build can tell a bundle made from other viewer sources than the checkout's.
#   cmake -DVIEWER_DIR=viewer -DBUNDLE_DIR=build/viewer-bundle -DMODE=write -P cmake/viewer_bundle_stamp.cmake
#   cmake ... -DMODE=check [-DCHECKED=file-to-touch] -P cmake/viewer_bundle_stamp.cmake
# scripts/bundle_viewer writes it after bundling; viewer/CMakeLists.txt checks it at build time.
foreach(var VIEWER_DIR BUNDLE_DIR MODE)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "viewer_bundle_stamp.cmake: -D${var}=... is required")
  endif()
endforeach()

# Relative paths are taken from the working directory (in -P mode, CMAKE_CURRENT_SOURCE_DIR).
get_filename_component(VIEWER_DIR "${VIEWER_DIR}" ABSOLUTE)
get_filename_component(BUNDLE_DIR "${BUNDLE_DIR}" ABSOLUTE)

# The inputs of viewer/build.mjs: itself, the npm lock (three.js and esbuild versions) and src/.
file(GLOB_RECURSE sources RELATIVE ${VIEWER_DIR} ${VIEWER_DIR}/src/*)
list(APPEND sources build.mjs package.json package-lock.json)
list(SORT sources)
set(listing "")
foreach(f ${sources})
  file(SHA256 ${VIEWER_DIR}/${f} h)
  string(APPEND listing "${h}  ${f}\n")
endforeach()
string(SHA256 stamp "${listing}")

set(stamp_file ${BUNDLE_DIR}/inputs.sha256)
set(remake "scripts/bundle_viewer ${BUNDLE_DIR} (scripts/setup runs it for \${CARAVAN_BUILD_DIR:-build}/viewer-bundle; the first run needs the network for npm ci)")
if(MODE STREQUAL "write")
  file(WRITE ${stamp_file} "${stamp}\n${listing}")
elseif(MODE STREQUAL "check")
  if(NOT EXISTS ${BUNDLE_DIR}/replay_template_data.cpp OR NOT EXISTS ${stamp_file})
    message(FATAL_ERROR "The replay viewer bundle is missing from ${BUNDLE_DIR}: run ${remake}, "
                        "or configure with -DCARAVAN_VIEWER=OFF to build without the viewer")
  endif()
  file(STRINGS ${stamp_file} recorded LIMIT_COUNT 1)
  if(NOT recorded STREQUAL stamp)
    message(FATAL_ERROR "The replay viewer bundle in ${BUNDLE_DIR} was made from other viewer sources "
                        "than viewer/ holds now (see ${stamp_file}): run ${remake}")
  endif()
  if(DEFINED CHECKED)
    file(TOUCH ${CHECKED})
  endif()
else()
  message(FATAL_ERROR "viewer_bundle_stamp.cmake: MODE must be write or check, not '${MODE}'")
endif()
