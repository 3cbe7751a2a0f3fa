# web: the browser UI that `station serve` serves (plain HTML/CSS and TypeScript compiled by tsc,
# no framework, nothing fetched at run time), built into ${CMAKE_BINARY_DIR}/web (the station's
# TRA_WEB_DIR), and its browser end-to-end test against the real station.
find_program(TRA_NODE node)
find_program(TRA_NPM npm)
find_program(TRA_NPX npx)
if(NOT TRA_NODE OR NOT TRA_NPM OR NOT TRA_NPX)
  message(FATAL_ERROR "web: node, npm and npx build the browser UI; `bash .ci/install-deps` installs them")
endif()

set(TRA_WEB_SOURCE ${CMAKE_CURRENT_SOURCE_DIR})
set(TRA_WEB_OUT ${CMAKE_BINARY_DIR}/web)

# npm ci only when node_modules is missing or the lock file changed: the stamp lives inside
# node_modules, so removing the folder removes the stamp too
set(TRA_NPM_STAMP ${TRA_WEB_SOURCE}/node_modules/.tra-npm-ci.stamp)
add_custom_command(
  OUTPUT ${TRA_NPM_STAMP}
  COMMAND ${TRA_NPM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${TRA_NPM_STAMP}
  DEPENDS ${TRA_WEB_SOURCE}/package.json ${TRA_WEB_SOURCE}/package-lock.json
  WORKING_DIRECTORY ${TRA_WEB_SOURCE}
  COMMENT "web: npm ci"
  VERBATIM)

# tsc compiles every src/ts/*.ts into <build>/web/js/*.js (ES modules the pages load)
file(GLOB TRA_WEB_TS CONFIGURE_DEPENDS ${TRA_WEB_SOURCE}/src/ts/*.ts)
set(TRA_WEB_JS "")
foreach(ts ${TRA_WEB_TS})
  get_filename_component(name ${ts} NAME_WE)
  list(APPEND TRA_WEB_JS ${TRA_WEB_OUT}/js/${name}.js)
endforeach()
add_custom_command(
  OUTPUT ${TRA_WEB_JS}
  COMMAND ${TRA_NPX} --no-install tsc -p ${TRA_WEB_SOURCE}/tsconfig.json --outDir ${TRA_WEB_OUT}/js
  DEPENDS ${TRA_WEB_TS} ${TRA_WEB_SOURCE}/tsconfig.json ${TRA_NPM_STAMP}
  WORKING_DIRECTORY ${TRA_WEB_SOURCE}
  COMMENT "web: tsc"
  VERBATIM)

# the pages and the stylesheet are copied as they are
file(GLOB TRA_WEB_STATIC CONFIGURE_DEPENDS ${TRA_WEB_SOURCE}/src/*.html ${TRA_WEB_SOURCE}/src/*.css)
set(TRA_WEB_COPIES "")
foreach(file ${TRA_WEB_STATIC})
  get_filename_component(name ${file} NAME)
  add_custom_command(
    OUTPUT ${TRA_WEB_OUT}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy ${file} ${TRA_WEB_OUT}/${name}
    DEPENDS ${file}
    COMMENT "web: ${name}"
    VERBATIM)
  list(APPEND TRA_WEB_COPIES ${TRA_WEB_OUT}/${name})
endforeach()

add_custom_target(web ALL DEPENDS ${TRA_WEB_JS} ${TRA_WEB_COPIES})

# the browser end-to-end test: starts the real station, drives Debian's chromium through
# playwright-core, saves a screenshot per stage under TRA_E2E_ARTIFACTS
add_test(NAME web_e2e
  COMMAND ${TRA_NODE} ${TRA_WEB_SOURCE}/test/e2e.mjs
          --station $<TARGET_FILE:station>
          --artifacts ${CMAKE_BINARY_DIR}/web-e2e-artifacts)
set_tests_properties(web_e2e PROPERTIES LABELS "web;browser" TIMEOUT 480)

# the foreign-page test (issue 31): a page on another origin embeds hostile requests to the real
# station, frames its UI and opens its WebSocket; the station must answer every one (4xx, JSON),
# stay up, and not be framed
add_test(NAME web_foreign_page
  COMMAND ${TRA_NODE} ${TRA_WEB_SOURCE}/test/foreign_page.mjs
          --station $<TARGET_FILE:station>
          --artifacts ${CMAKE_BINARY_DIR}/web-foreign-artifacts)
set_tests_properties(web_foreign_page PROPERTIES LABELS "web;browser" TIMEOUT 180)

# the stream-size test (issue 34): a 1280x720 stream, larger than the scenes' 640x480 offscreen
# buffer, reaches the Live page at that size, and 4000x4000 is refused before the station listens
add_test(NAME web_stream_size
  COMMAND ${TRA_NODE} ${TRA_WEB_SOURCE}/test/stream_size.mjs
          --station $<TARGET_FILE:station>
          --artifacts ${CMAKE_BINARY_DIR}/web-stream-size-artifacts)
set_tests_properties(web_stream_size PROPERTIES LABELS "web;browser" TIMEOUT 180)

# the evaluation pages' test: two tiny checkpoints, a job queued, followed live, cancelled, failed
# and retried from the Evaluate page, its results in the suite view; two blind comparisons judged
# in the Arena (no policy or episode named before the verdict) and the Leaderboard after each
add_test(NAME web_evaluate
  COMMAND ${TRA_NODE} ${TRA_WEB_SOURCE}/test/evaluate.mjs
          --station $<TARGET_FILE:station>
          --artifacts ${CMAKE_BINARY_DIR}/web-evaluate-artifacts)
set_tests_properties(web_evaluate PROPERTIES LABELS "web;browser" TIMEOUT 600)
